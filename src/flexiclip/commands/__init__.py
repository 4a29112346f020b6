"""Implementations of the ``flexiclip`` sub-commands (the parser lives in ``flexiclip.cli``)."""
