"""The renderer's options (:class:`RenderConfig`), checked by :meth:`RenderConfig.validate`."""

from __future__ import annotations

import numbers
from dataclasses import dataclass

from flexiclip.errors import FlexiClipError

__all__ = ["RenderConfig"]


@dataclass
class RenderConfig:
    """Renderer options.

    Attributes
    ----------
    size : int
        Output image side in pixels (default 256).
    supersample : int
        Samples per pixel along each axis, averaged for anti-aliasing (default 2).
    background : tuple of float
        RGB in [0, 1] the drawing is composited over (default white).
    prefilter : bool
        Box-filter textures down to the sample resolution when they are an
        integer multiple of it (default True): the same result at rest, less
        aliasing under shrinking and faster lookups.
    chunk_frames : int
        Frames rendered per pass to bound memory; 0 renders all at once (default).
        Memory grows with the covered area, ``frames * (size * supersample)²``:
        about 250-350 MB for 24 frames of the sample cliparts at 256 px,
        supersample 2, forward and backward.
    """

    size: int = 256
    supersample: int = 2
    background: tuple[float, float, float] = (1.0, 1.0, 1.0)
    prefilter: bool = True
    chunk_frames: int = 0

    def validate(self) -> None:
        """Raise :class:`FlexiClipError` (one line) for an option out of its range."""

        def integer(x: object) -> bool:
            return isinstance(x, numbers.Integral) and not isinstance(x, bool)

        if not (integer(self.size) and 8 <= int(self.size) <= 4096):
            raise FlexiClipError(f"render size must be an integer from 8 to 4096 pixels, got {self.size!r}")
        if not (integer(self.supersample) and 1 <= int(self.supersample) <= 8):
            raise FlexiClipError(f"render supersample must be an integer from 1 to 8, got {self.supersample!r}")
        bg = tuple(self.background)
        if len(bg) != 3 or not all(isinstance(c, numbers.Real) and 0.0 <= float(c) <= 1.0 for c in bg):
            raise FlexiClipError(f"render background must be three numbers in [0, 1] (RGB), got {self.background!r}")
        if not (integer(self.chunk_frames) and int(self.chunk_frames) >= 0):
            raise FlexiClipError(
                f"render chunk_frames must be an integer >= 0 (0 = all frames), got {self.chunk_frames!r}"
            )
