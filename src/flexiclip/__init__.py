"""FlexiClip: locality-preserving free-form clipart animation."""

from __future__ import annotations

__version__ = "0.1.0"

from flexiclip.clipart.load import load  # noqa: E402

__all__ = ["load", "__version__"]
