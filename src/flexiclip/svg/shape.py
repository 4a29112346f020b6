"""``SvgShape``: one drawable SVG path flattened into canvas coordinates."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flexiclip.svg.paint import ShapePaint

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
        (:mod:`flexiclip.svg.paint`); ``None`` for flat colours.
    """

    points: np.ndarray
    commands: str
    attributes: dict[str, str] = field(default_factory=dict)
    paint: ShapePaint | None = None
