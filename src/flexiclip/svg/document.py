"""SVG bytes → flattened shapes (geometry) plus the source document (paint) on one canvas."""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from flexiclip.svg.canvas import apply_affine, viewbox_to_canvas
from flexiclip.clipart.clipart import SvgShape
from flexiclip.clipart.paint import Gradient, ShapePaint, gradient_paint, parse_gradient
from flexiclip.clipart.svg_geometry import parse_transform
from flexiclip.svg.svg_security import parse_svg_safely
from flexiclip.clipart.svg_shapes import _paint_attributes, _precheck, _Raw, _root_viewbox, _Walker
from flexiclip.clipart.svg_source import SvgSource, inline_uses, sanitise
from flexiclip.clipart.svg_style import ComputedStyle, parse_length, parse_numbers

_URL_ID = re.compile(r"^\s*url\(\s*['\"]?#([^'\")\s]+)['\"]?\s*\)", re.IGNORECASE)


@dataclass
class SvgDocument:
    """A parsed SVG clipart.

    Attributes
    ----------
    shapes : list of SvgShape
        Flattened geometry in canvas pixels, document order (``<use>`` expanded),
        each with its gradient paint in ``SvgShape.paint``.
    source : SvgSource
        The sanitised source document, for textures and paint-keeping exports.
    """

    shapes: list[SvgShape]
    source: SvgSource


def _gradient_of(value: str, gradients: dict[str, Gradient]) -> Gradient | None:
    m = _URL_ID.match(value)
    return gradients.get(m.group(1)) if m is not None else None


def _shape_paint(raw: _Raw, canvas: np.ndarray, gradients: dict[str, Gradient]) -> ShapePaint | None:
    """Gradient paint of one raw shape placed on the canvas (``None`` without gradients)."""
    v = raw.style.values
    fill_g, stroke_g = _gradient_of(v["fill"], gradients), _gradient_of(v["stroke"], gradients)
    if fill_g is None and stroke_g is None:
        return None
    to_canvas = canvas @ raw.matrix
    try:
        local = apply_affine(np.linalg.inv(raw.matrix), raw.points) if len(raw.points) else raw.points
    except np.linalg.LinAlgError:
        return None
    fill = None if fill_g is None else gradient_paint(fill_g, to_canvas, raw.commands, local,
                                                      float(v["fill-opacity"]))
    stroke = None if stroke_g is None else gradient_paint(stroke_g, to_canvas, raw.commands, local,
                                                          float(v["stroke-opacity"]))
    return ShapePaint(fill=fill, stroke=stroke)


def parse_svg_document(data: bytes, size: int, name: str = "SVG", max_commands: int = 200_000) -> SvgDocument:
    """Parse an SVG document onto a ``size × size`` canvas.

    Parameters
    ----------
    data : bytes
        The SVG document (checked by :func:`svg_security.parse_svg_safely`).
    size : int
        Canvas side in pixels; the view box (else ``width``/``height``, else
        the drawing's bounds) is fitted onto it keeping aspect ratio, centred.
    name : str
        File name used in messages.
    max_commands : int
        Limit on the total number of path commands.

    Returns
    -------
    SvgDocument
        ``shapes`` exactly as :func:`svg_shapes.parse_svg_shapes` returns them
        and the ``source`` they were walked from.

    Raises
    ------
    InputError
        Unsafe or malformed XML, or more than ``max_commands`` commands.
    """
    root = parse_svg_safely(data, name)
    _precheck(root, name, max_commands)
    probe = _Walker(root, name, max_commands)
    probe.expanded_count(root)  # bounds the <use> expansion before it is made
    vb = parse_numbers(root.get("viewBox"))
    if len(vb) == 4 and vb[2] > 0 and vb[3] > 0:
        viewport = (vb[2], vb[3])
    else:
        viewport = (parse_length(root.get("width"), 100.0) or 100.0, parse_length(root.get("height"), 100.0) or 100.0)
    inlined = inline_uses(root, probe.ids, viewport)
    sanitise(inlined, name)
    walker = _Walker(inlined, name, max_commands, ids=probe.ids)
    root_matrix = parse_transform(inlined.get("transform"), name)  # SVG 2: transform on <svg>
    walker.walk(inlined, ComputedStyle(), root_matrix, viewport)
    box = _root_viewbox(inlined, walker.shapes)
    canvas = viewbox_to_canvas(box, size) if box is not None else np.eye(3)
    canvas_scale = float(canvas[0, 0])
    gradients = {k: g for k in walker.ids if (g := parse_gradient(k, walker.ids, walker.rules, viewport)) is not None}
    shapes = [
        SvgShape(
            points=apply_affine(canvas, r.points) if len(r.points) else np.zeros((0, 2)),
            commands=r.commands,
            attributes=_paint_attributes(r, canvas_scale, walker.paint_servers),
            paint=_shape_paint(r, canvas, gradients),
        )
        for r in walker.shapes
    ]
    source = SvgSource(
        root=inlined,
        canvas=canvas,
        root_transform=root_matrix,
        elements=[r.element for r in walker.shapes],
        matrices=[canvas @ r.matrix for r in walker.shapes],
        element_matrices={k: canvas @ m for k, m in walker.element_matrices.items()},
        rules=walker.rules,
    )
    return SvgDocument(shapes, source)

