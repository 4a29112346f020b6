"""SVG bytes → flattened shapes (geometry) plus the source document (paint) on one canvas."""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from flexiclip.errors import FlexiClipError, InputError
from flexiclip.svg.canvas import apply_affine, viewbox_to_canvas
from flexiclip.svg.geometry import curve_bounds, parse_transform
from flexiclip.svg.media import resolve_media
from flexiclip.svg.names import local_tag
from flexiclip.svg.paint import Gradient, ShapePaint, gradient_paint, parse_gradient
from flexiclip.svg.security import parse_svg_safely
from flexiclip.svg.shape import SvgShape
from flexiclip.svg.source import SvgSource, inline_uses, sanitise
from flexiclip.svg.style import (
    ComputedStyle,
    PaintLookup,
    fmt,
    parse_length,
    parse_numbers,
    resolve_paint,
    url_id,
)
from flexiclip.svg.walk import RawShape, Walker, check_range, precheck_commands

logger = logging.getLogger(__name__)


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
    key = url_id(value)
    return gradients.get(key) if key is not None else None


def _shape_paint(raw: RawShape, canvas: np.ndarray, gradients: dict[str, Gradient]) -> ShapePaint | None:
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


def _paint_attributes(raw: RawShape, canvas_scale: float, servers: PaintLookup) -> dict[str, str]:
    """SVG paint attribute strings of a shape, lengths scaled to canvas pixels."""
    st = raw.style
    v = st.values
    fill, fill_alpha = resolve_paint(v["fill"], v["color"], servers)
    stroke, stroke_alpha = resolve_paint(v["stroke"], v["color"], servers)
    scale = raw.scale * canvas_scale
    attrs = {
        "fill": fill,
        "fill-opacity": fmt(float(v["fill-opacity"]) * fill_alpha),
        "fill-rule": "evenodd" if v["fill-rule"].strip().lower() == "evenodd" else "nonzero",
        "stroke": stroke,
        "stroke-width": fmt(st.stroke_width * scale),
        "stroke-opacity": fmt(float(v["stroke-opacity"]) * stroke_alpha),
        "opacity": fmt(st.opacity),
    }
    if stroke != "none":
        for key, default in (("stroke-linecap", "butt"), ("stroke-linejoin", "miter"), ("stroke-miterlimit", "4")):
            if v[key].strip().lower() != default:
                attrs[key] = v[key].strip()
        if st.dasharray is not None:
            attrs["stroke-dasharray"] = " ".join(fmt(d * scale) for d in st.dasharray)
            if st.dashoffset:
                attrs["stroke-dashoffset"] = fmt(st.dashoffset * scale)
    if "paint-order" in v:
        attrs["paint-order"] = v["paint-order"]
    if v["visibility"].strip().lower() in ("hidden", "collapse"):
        attrs["visibility"] = "hidden"
    if st.hidden:
        attrs["display"] = "none"
    return attrs


def _root_viewbox(root: ET.Element, raws: list[RawShape]) -> tuple[float, float, float, float] | None:
    """The root view box, else ``0 0 width height``, else the visible drawing's bounds."""
    vb = parse_numbers(root.get("viewBox"))
    if len(vb) == 4 and vb[2] > 0 and vb[3] > 0:
        return (vb[0], vb[1], vb[2], vb[3])
    w = parse_length(root.get("width"), 0.0)
    h = parse_length(root.get("height"), 0.0)
    if w and h and w > 0 and h > 0 and not str(root.get("width")).strip().endswith("%"):
        return (0.0, 0.0, w, h)
    boxes = []
    for r in raws:
        b = curve_bounds(r.commands, r.points)
        if b is not None and not r.style.hidden:
            pad = 0.5 * r.style.stroke_width * r.scale if r.style.values["stroke"] != "none" else 0.0
            boxes.append(b + np.array([-pad, -pad, pad, pad]))
    if not boxes:
        return None
    lo = np.min([b[:2] for b in boxes], axis=0)
    hi = np.max([b[2:] for b in boxes], axis=0)
    extent = max(float(hi[0] - lo[0]), float(hi[1] - lo[1]))
    if not (extent > 0 and np.isfinite(extent)):
        return None
    w_box = max(float(hi[0] - lo[0]), 1e-9 * extent)  # a straight line still gets a box
    h_box = max(float(hi[1] - lo[1]), 1e-9 * extent)
    return (float(lo[0]), float(lo[1]), w_box, h_box)


def _resolve_media(root: ET.Element) -> None:
    """Decide every ``<style>`` sheet's ``@media`` blocks for the document's size, in place (:mod:`.media`)."""
    vb = parse_numbers(root.get("viewBox"))
    box = (vb[2], vb[3]) if len(vb) == 4 else (100.0, 100.0)
    size = []
    for key, fallback in (("width", box[0]), ("height", box[1])):
        text = (root.get(key) or "").strip()
        size.append(fallback if not text or text.endswith("%") else parse_length(text, fallback) or fallback)
    for el in root.iter():
        if local_tag(el) == "style" and el.text and "@media" in el.text.lower():
            el.text = resolve_media(el.text, size[0], size[1])


def parse_svg_document(data: bytes, size: int, name: str = "SVG", max_commands: int = 200_000) -> SvgDocument:
    """Parse an SVG document onto a ``size × size`` canvas.

    Parameters
    ----------
    data : bytes
        The SVG document (checked by :func:`flexiclip.svg.security.parse_svg_safely`).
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
        ``shapes``: one per drawable element in document order (``<use>``
        expanded), each ``points`` ``(P, 2)`` float64 canvas pixels; hidden
        elements are kept with ``display="none"`` / ``visibility="hidden"``
        attributes. ``source``: the document they were walked from.

    Raises
    ------
    InputError
        Unsafe or malformed XML, more than ``max_commands`` commands,
        coordinates out of range (:data:`flexiclip.svg.walk.MAX_COORDINATE`),
        or any other failure of the parser on this file (one line; the
        traceback is logged at debug level).
    """
    try:
        return _parse(data, size, name, max_commands)
    except FlexiClipError:
        raise
    except Exception as exc:  # noqa: BLE001 - a parser bug on odd input must still be a one-line error
        logger.debug("%s: parser failure", name, exc_info=True)
        raise InputError(f"{name}: cannot be read ({type(exc).__name__} in the SVG parser: "
                         f"{' '.join(str(exc).split())[:100]}); please report this file") from None


def _parse(data: bytes, size: int, name: str, max_commands: int) -> SvgDocument:
    """:func:`parse_svg_document` without its catch-all (same arguments)."""
    root = parse_svg_safely(data, name)
    precheck_commands(root, name, max_commands)
    _resolve_media(root)
    probe = Walker(root, name, max_commands)
    probe.expanded_count(root)  # bounds the <use> expansion before it is made
    vb = parse_numbers(root.get("viewBox"))
    if len(vb) == 4 and vb[2] > 0 and vb[3] > 0:
        check_range(vb, name, "viewBox value")
        viewport = (vb[2], vb[3])
    else:
        viewport = (parse_length(root.get("width"), 100.0) or 100.0, parse_length(root.get("height"), 100.0) or 100.0)
        check_range(viewport, name, "<svg> width or height")
    inlined = inline_uses(root, probe.ids, viewport)
    sanitise(inlined, name)
    walker = Walker(inlined, name, max_commands, ids=probe.ids)
    root_matrix = parse_transform(inlined.get("transform"), name)  # SVG 2: transform on <svg>
    check_range(root_matrix, name, "<svg> transform")
    walker.walk(inlined, ComputedStyle(), root_matrix, viewport)
    box = _root_viewbox(inlined, walker.shapes)
    canvas = viewbox_to_canvas(box, size) if box is not None else np.eye(3)
    check_range(canvas, name, "view box → canvas scale or offset", "canvas pixels",
                "the view box is too small for its drawing or too far from it")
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


def parse_svg_shapes(data: bytes, size: int, name: str = "SVG", max_commands: int = 200_000) -> list[SvgShape]:
    """The shapes of :func:`parse_svg_document` alone (same arguments, same errors).

    Returns
    -------
    list of SvgShape
        One per drawable element in document order, ``points`` ``(P, 2)`` canvas pixels.
    """
    return parse_svg_document(data, size, name, max_commands).shapes
