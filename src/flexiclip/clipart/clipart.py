"""The loaded clipart: vector shapes, raster texture and rig."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from flexiclip.rig.rig import Rig

if TYPE_CHECKING:  # pragma: no cover
    from flexiclip.clipart.paint import ShapePaint
    from flexiclip.clipart.svg_source import SvgSource

#: Number of points each path command consumes from ``SvgShape.points``.
COMMAND_POINTS: dict[str, int] = {"M": 1, "L": 1, "Q": 2, "C": 3, "Z": 0}


@dataclass
class SvgShape:
    """One drawable SVG path, flattened into canvas coordinates.

    Transforms are already applied and arcs/basic shapes converted to path
    commands, so deforming ``points`` and re-emitting ``commands`` reproduces
    the shape.

    Attributes
    ----------
    points : np.ndarray
        ``(P, 2)`` float64, every anchor and control point in canvas pixels,
        in drawing order.
    commands : str
        Absolute path commands, one letter each, from ``"MLQCZ"``; command
        ``k`` consumes ``COMMAND_POINTS[k]`` consecutive points.
    attributes : dict[str, str]
        Paint attributes as SVG attribute strings (``fill``, ``fill-opacity``,
        ``stroke``, ``stroke-width`` already scaled to the canvas,
        ``stroke-opacity``, ``opacity``, ``fill-rule``, ...); a gradient
        paint appears here as its mean colour.
    paint : ShapePaint or None
        The gradients painting the shape's fill / stroke, placed on the canvas
        (:mod:`flexiclip.clipart.paint`); ``None`` for flat colours.
    """

    points: np.ndarray
    commands: str
    attributes: dict[str, str] = field(default_factory=dict)
    paint: "ShapePaint | None" = None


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
    source: "SvgSource | None" = field(default=None, repr=False)

    @property
    def texture(self) -> np.ndarray:
        """``(H, W, 4)`` premultiplied RGBA of the whole clipart (layers composited)."""
        out = np.zeros_like(self.textures[0])
        for layer in self.textures:  # back to front, "over" operator
            out = layer + out * (1.0 - layer[..., 3:4])
        return out

    @property
    def alpha(self) -> np.ndarray:
        """``(H, W)`` float32 coverage of the whole clipart at texture resolution."""
        return self.texture[..., 3]
