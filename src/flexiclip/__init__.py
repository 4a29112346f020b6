"""FlexiClip: locality-preserving free-form clipart animation."""

from __future__ import annotations

__version__ = "0.1.0"
