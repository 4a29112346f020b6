"""The ``flexiclip`` sub-commands, one module each: ``HELP``, ``add_arguments(parser)`` and
``run(args) -> int`` (:mod:`flexiclip.cli` holds the table). They map options onto the
library's entry points (:mod:`flexiclip.api`) and print; they hold no pipeline logic."""
