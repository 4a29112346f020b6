"""SVG document → flat list of :class:`SvgShape` in canvas coordinates.

The document is parsed once, safely (:func:`svg_security.parse_svg_safely`),
and its element tree walked in document order. Each drawable element
(``path``, ``rect``, ``circle``, ``ellipse``, ``line``, ``polyline``,
``polygon``, also through ``<use>``) gives exactly one shape, hidden or not, so
AniClipart layer files (1-based ``<path>`` order) index ``shapes`` directly.
Group transforms are composed and applied to the points; the view box is
mapped onto the square canvas with :func:`canvas.viewbox_to_canvas`.

Not represented in the flattened shapes: text and ``<image>`` (skipped with a
warning), clip paths, masks, filters and markers (ignored); gradient and
pattern paints become their mean colour. Textures do not come from the shapes
but from the source document itself (:mod:`svg_document`, :mod:`svg_source`),
and gradients are kept beside each shape as :class:`paint.ShapePaint`.
"""

from __future__ import annotations

import logging
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from flexiclip.svg.canvas import apply_affine
from flexiclip.clipart.clipart import SvgShape
from flexiclip.clipart.svg_geometry import (
    Commands,
    curve_bounds,
    ellipse_commands,
    fit_viewbox,
    parse_transform,
    path_commands,
    poly_commands,
    rect_commands,
    translate,
)
from flexiclip.clipart.svg_style import (
    ComputedStyle,
    CssRule,
    PaintLookup,
    declared_properties,
    fmt,
    gradient_mean_color,
    parse_color,
    parse_length,
    parse_numbers,
    parse_opacity,
    parse_stylesheet,
    resolve_paint,
)
from flexiclip.errors import InputError
from flexiclip.svg.canvas import apply_affine, viewbox_to_canvas
from flexiclip.svg.svg_security import parse_svg_safely

logger = logging.getLogger(__name__)

SVG_NS = "http://www.w3.org/2000/svg"
_XLINK_HREF = "{http://www.w3.org/1999/xlink}href"
_SHAPE_TAGS = frozenset({"path", "rect", "circle", "ellipse", "line", "polyline", "polygon"})
_CONTAINER_TAGS = frozenset({"g", "a", "svg", "switch"})
_MAX_DEPTH = 200
_PATH_LETTERS = re.compile(r"[MLHVCSQTZmlhvcsqtz]")


def _local(tag: object) -> str | None:
    """Tag name in the SVG namespace (or none), ``None`` for foreign elements."""
    text = str(tag)
    if text.startswith("{"):
        ns, _, local = text[1:].partition("}")
        return local if ns == SVG_NS else None
    return text


@dataclass
class _Raw:
    """A shape in root user units before the canvas map."""

    commands: str
    points: np.ndarray
    style: ComputedStyle
    scale: float  # sqrt |det| of the element → root linear map
    element: ET.Element
    matrix: np.ndarray  # (3, 3) element user units → root user units


class _Walker:
    """Document-order traversal with the CSS cascade and transform stack."""

    def __init__(self, root: ET.Element, name: str, max_commands: int,
                 ids: dict[str, ET.Element] | None = None) -> None:
        self.name = name
        self.max_commands = max_commands
        self.max_elements = max(max_commands, 10_000)
        self.visited = 0
        self.num_commands = 0
        self.shapes: list[_Raw] = []
        self.element_matrices: dict[int, np.ndarray] = {}
        self.ids: dict[str, ET.Element] = {}
        self.rules: list[CssRule] = []
        for el in root.iter():
            if _local(el.tag) == "style" and el.text:
                self.rules += parse_stylesheet(el.text, start_order=len(self.rules))
            if el.get("id") is not None:
                self.ids.setdefault(el.get("id", ""), el)
        if ids is not None:  # ids of the document before <use> inlining (copies come second)
            self.ids = dict(ids)
        self.paint_servers: dict[str, tuple[float, float, float, float] | None] = {}
        for key, el in self.ids.items():
            tag = _local(el.tag)
            if tag in ("linearGradient", "radialGradient"):
                self.paint_servers[key] = gradient_mean_color(self._stops(el, set()))
            elif tag == "pattern":
                self.paint_servers[key] = (0.5, 0.5, 0.5, 1.0)
                logger.warning("%s: pattern paint #%s drawn as flat grey", name, key)

    def _stops(self, grad: ET.Element, seen: set[str]) -> list[tuple[float, tuple[float, float, float, float]]]:
        stops = []
        for st in grad:
            if _local(st.tag) != "stop":
                continue
            decl = declared_properties(dict(st.attrib), "stop", self.rules)
            off_text = st.get("offset", "0").strip()
            off = parse_opacity(off_text) or 0.0
            rgba = parse_color(decl.get("stop-color", "black")) or (0.0, 0.0, 0.0, 1.0)
            op = parse_opacity(decl.get("stop-opacity"))
            stops.append((off, rgba[:3] + (rgba[3] * (1.0 if op is None else op),)))
        href = (grad.get("href") or grad.get(_XLINK_HREF) or "").strip()
        if not stops and href.startswith("#") and href[1:] not in seen:
            ref = self.ids.get(href[1:])
            if ref is not None:
                return self._stops(ref, seen | {href[1:]})
        return stops

    def expanded_count(self, el: ET.Element, depth: int = 0, active: set[int] | None = None,
                       memo: dict[int, int] | None = None) -> int:
        """Number of elements the walk will visit from ``el`` (``<use>`` expanded), memoised.

        Raises :class:`InputError` as soon as it passes the element limit, so an
        exponential ``<use>`` chain is refused in time linear in the file size.
        """
        active = set() if active is None else active
        memo = {} if memo is None else memo
        if depth > _MAX_DEPTH:
            raise InputError(f"{self.name}: elements nested more than {_MAX_DEPTH} deep; flatten the groups")
        key = id(el)
        if key in memo:
            return memo[key]
        if key in active:  # a cycle: the walk skips it
            return 0
        active.add(key)
        tag = _local(el.tag)
        n = 1
        if tag == "use":
            href = (el.get("href") or el.get(_XLINK_HREF) or "").strip()
            target = self.ids.get(href[1:]) if href.startswith("#") else None
            if target is not None:
                n += self.expanded_count(target, depth + 1, active, memo)
        elif tag in _CONTAINER_TAGS or tag == "symbol":
            n += sum(self.expanded_count(child, depth + 1, active, memo) for child in el)
        if n > self.max_elements:
            raise InputError(f"{self.name}: more than {self.max_elements} elements (after expanding <use>); "
                             "simplify the drawing")
        active.discard(key)
        memo[key] = n
        return n

    # -- traversal -------------------------------------------------------------------------
    def walk(self, el: ET.Element, style: ComputedStyle, matrix: np.ndarray, viewport: tuple[float, float],
             depth: int = 0, ancestors: tuple[str, ...] = (), via_use: bool = False) -> None:
        """Visit ``el`` with its parent's style and matrix.

        ``ancestors`` holds the ids of the ancestors (document and ``<use>``
        chain); ``via_use`` is true when ``el`` is the target of a ``<use>``.
        """
        self.visited += 1
        if self.visited > self.max_elements:
            raise InputError(f"{self.name}: more than {self.max_elements} elements (after expanding <use>); "
                             "simplify the drawing")
        if depth > _MAX_DEPTH:
            raise InputError(f"{self.name}: elements nested more than {_MAX_DEPTH} deep; flatten the groups")
        tag = _local(el.tag)
        if tag is None:
            return
        attrib = dict(el.attrib)
        if "id" in attrib:  # ancestors' ids: a <use> of one of them would recurse forever
            ancestors = ancestors + (attrib["id"],)
        declared = declared_properties(attrib, tag, self.rules)
        diag = math.sqrt((viewport[0] ** 2 + viewport[1] ** 2) / 2.0)
        style = style.child(declared, diag)
        if depth > 0:  # the root's transform is applied by the caller
            matrix = matrix @ parse_transform(declared.get("transform"), self.name)
        self.element_matrices[id(el)] = matrix
        if tag in _SHAPE_TAGS:
            self._add_shape(el, tag, attrib, style, matrix, viewport)
        elif tag == "use":
            self._use(attrib, style, matrix, viewport, depth, ancestors)
        elif tag in _CONTAINER_TAGS or (tag == "symbol" and via_use):
            if tag == "svg" and depth > 0:
                matrix, viewport = self._nested_viewport(attrib, matrix, viewport)
            for child in el:
                self.walk(child, style, matrix, viewport, depth + 1, ancestors)
                if tag == "switch" and _local(child.tag) is not None:
                    break  # <switch> renders its first direct child only
        elif tag == "image":
            logger.info("%s: <image> is drawn in the texture and moves as a whole in vector frames", self.name)
        elif tag == "text":
            logger.warning("%s: <text> elements are not supported and are skipped", self.name)

    def _nested_viewport(self, attrib: dict[str, str], matrix: np.ndarray,
                         viewport: tuple[float, float]) -> tuple[np.ndarray, tuple[float, float]]:
        x = parse_length(attrib.get("x"), viewport[0]) or 0.0
        y = parse_length(attrib.get("y"), viewport[1]) or 0.0
        w = parse_length(attrib.get("width", "100%"), viewport[0]) or viewport[0]
        h = parse_length(attrib.get("height", "100%"), viewport[1]) or viewport[1]
        matrix = matrix @ translate(x, y)
        vb = parse_numbers(attrib.get("viewBox"))
        if len(vb) == 4 and vb[2] > 0 and vb[3] > 0:
            matrix = matrix @ fit_viewbox((vb[0], vb[1], vb[2], vb[3]), w, h)
            return matrix, (vb[2], vb[3])
        return matrix, (w, h)

    def _use(self, attrib: dict[str, str], style: ComputedStyle, matrix: np.ndarray,
             viewport: tuple[float, float], depth: int, ancestors: tuple[str, ...]) -> None:
        href = (attrib.get("href") or attrib.get(_XLINK_HREF) or "").strip()
        if not href.startswith("#"):
            return
        key = href[1:]
        target = self.ids.get(key)
        if target is None or key in ancestors:
            if key in ancestors:
                logger.warning("%s: <use> of #%s refers to its own ancestor; skipped", self.name, key)
            return
        x = parse_length(attrib.get("x"), viewport[0]) or 0.0
        y = parse_length(attrib.get("y"), viewport[1]) or 0.0
        matrix = matrix @ translate(x, y)
        if _local(target.tag) == "symbol":
            vb = parse_numbers(target.get("viewBox"))
            w = parse_length(attrib.get("width", "100%"), viewport[0]) or viewport[0]
            h = parse_length(attrib.get("height", "100%"), viewport[1]) or viewport[1]
            if len(vb) == 4 and vb[2] > 0 and vb[3] > 0:
                matrix = matrix @ fit_viewbox((vb[0], vb[1], vb[2], vb[3]), w, h)
                viewport = (vb[2], vb[3])
        self.walk(target, style, matrix, viewport, depth + 1, ancestors, via_use=True)

    def _add_shape(self, el: ET.Element, tag: str, attrib: dict[str, str], style: ComputedStyle, matrix: np.ndarray,
                   viewport: tuple[float, float]) -> None:
        vw, vh = viewport
        diag = math.sqrt((vw**2 + vh**2) / 2.0)

        def length(key: str, ref: float, default: float = 0.0) -> float:
            value = parse_length(attrib.get(key), ref)
            return default if value is None else value

        geometry: Commands
        if tag == "path":
            geometry = path_commands(attrib.get("d", ""), self.name)
        elif tag == "rect":
            rx_v = parse_length(attrib.get("rx"), vw)
            ry_v = parse_length(attrib.get("ry"), vh)
            rx = rx_v if rx_v is not None else (ry_v or 0.0)
            ry = ry_v if ry_v is not None else rx
            geometry = rect_commands(length("x", vw), length("y", vh), length("width", vw),
                                     length("height", vh), rx, ry)
        elif tag == "circle":
            r = length("r", diag)
            geometry = ellipse_commands(length("cx", vw), length("cy", vh), r, r)
        elif tag == "ellipse":
            rx_v = parse_length(attrib.get("rx"), vw)
            ry_v = parse_length(attrib.get("ry"), vh)
            rx = rx_v if rx_v is not None else (ry_v or 0.0)
            ry = ry_v if ry_v is not None else rx
            geometry = ellipse_commands(length("cx", vw), length("cy", vh), rx, ry)
        elif tag == "line":
            geometry = ("ML", [(length("x1", vw), length("y1", vh)), (length("x2", vw), length("y2", vh))])
        else:
            geometry = poly_commands(parse_numbers(attrib.get("points")), closed=tag == "polygon")
        commands, pts = geometry
        self.num_commands += len(commands)
        if self.num_commands > self.max_commands:
            raise InputError(f"{self.name}: more than {self.max_commands} path commands; "
                             "simplify the drawing or raise max_path_commands")
        points = apply_affine(matrix, np.asarray(pts, dtype=np.float64).reshape(-1, 2))
        scale = math.sqrt(abs(float(np.linalg.det(matrix[:2, :2]))))
        self.shapes.append(_Raw(commands, points, style, scale, el, matrix))


def _precheck(root: ET.Element, name: str, max_commands: int) -> None:
    """Refuse huge documents before the (slow) path parse: count command letters."""
    total = 0
    for el in root.iter():
        tag = _local(el.tag)
        if tag == "path":
            total += len(_PATH_LETTERS.findall(el.get("d", "")))
        elif tag in ("polyline", "polygon"):
            total += len(parse_numbers(el.get("points"))) // 2
        if total > max_commands:
            raise InputError(f"{name}: more than {max_commands} path commands; "
                             "simplify the drawing or raise max_path_commands")


def _paint_attributes(raw: _Raw, canvas_scale: float, servers: PaintLookup) -> dict[str, str]:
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


def _root_viewbox(root: ET.Element, raws: list[_Raw]) -> tuple[float, float, float, float] | None:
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


def parse_svg_shapes(data: bytes, size: int, name: str = "SVG", max_commands: int = 200_000) -> list[SvgShape]:
    """Parse an SVG document into shapes on a ``size × size`` canvas.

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
    list of SvgShape
        One per drawable element in document order; each ``points`` is
        ``(P, 2)`` float64 canvas pixels. Hidden elements are kept with
        ``display="none"`` / ``visibility="hidden"`` attributes.

    Raises
    ------
    InputError
        Unsafe or malformed XML, or more than ``max_commands`` commands.
    """
    from flexiclip.clipart.svg_document import parse_svg_document  # the walk lives there (module size)

    return parse_svg_document(data, size, name, max_commands).shapes
