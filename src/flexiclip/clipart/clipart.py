"""The loaded clipart: vector shapes, raster textures, the source document and the rig."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flexiclip.rig.rig import Rig
from flexiclip.svg.shape import SvgShape
from flexiclip.svg.source import SvgSource


@dataclass
class Clipart:
    """A clipart normalised onto a square canvas of ``size`` pixels.

    Attributes
    ----------
    name : str
        File stem, used for run folder names and messages.
    size : int
        Canvas side in pixels; all coordinates are canvas pixels.
    supersample : int
        Texture resolution factor: textures are ``size * supersample`` square.
    textures : np.ndarray
        ``(L, H, W, 4)`` float32 premultiplied RGBA in [0, 1], one per layer
        (``L = 1`` without layers), ``H = W = size * supersample``.
    shapes : list[SvgShape]
        Vector geometry in document order; empty for raster input.
    rig : Rig
        Keypoints, skeleton and layers.
    kind : str
        ``"svg"`` or ``"raster"``.
    source : SvgSource or None
        The sanitised source document the textures were rendered from (SVG
        input only); vector exports keep its paint.
    """

    name: str
    size: int
    supersample: int
    textures: np.ndarray
    shapes: list[SvgShape]
    rig: Rig
    kind: str = "svg"
    source: SvgSource | None = field(default=None, repr=False)

    @property
    def texture(self) -> np.ndarray:
        """``(H, W, 4)`` premultiplied RGBA of the whole clipart (layers composited)."""
        if len(self.textures) == 1:  # (the "over" below would leave it as it is)
            only: np.ndarray = self.textures[0].copy()
            return only
        out: np.ndarray = np.zeros_like(self.textures[0])
        for layer in self.textures:  # back to front, "over" operator
            out = layer + out * (1.0 - layer[..., 3:4])
        return out

    @property
    def alpha(self) -> np.ndarray:
        """``(H, W)`` float32 coverage of the whole clipart at texture resolution."""
        return self.texture[..., 3]
