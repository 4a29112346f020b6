"""Paint servers of an SVG clipart: linear and radial gradients, resolved and placed on the canvas.

A gradient is parsed once per document (``href`` inheritance, defaults and
percentages resolved) into a :class:`Gradient`. Each shape painted by one gets
a :class:`GradientPaint`: the gradient plus the ``(3, 3)`` map ``to_canvas``
from the gradient's own coordinates (those of ``Gradient.geometry``) to canvas
pixels at rest. It already composes, right to left, ``gradientTransform``, the
shape's bounding box (``objectBoundingBox`` units) and the element's
transforms with the canvas map, so an exporter (vector frames, Lottie) needs
only ``to_canvas``:

- linear: colour at canvas point ``p`` is the stop colour at
  ``t = ((q - p1) · (p2 - p1)) / |p2 - p1|²`` with ``q = to_canvas⁻¹ p``,
  ``p1 = (x1, y1)``, ``p2 = (x2, y2)``;
- radial: ``q`` on the circle of centre ``(cx, cy)`` and radius ``r`` has
  ``t = 1``, the focal circle ``(fx, fy, fr)`` has ``t = 0``.

A part that moves by the affine map ``A`` (``(2, 3)``, e.g. from
:func:`flexiclip.export.shape_affine_fit.shape_affine_fit`) carries its paint
with :meth:`GradientPaint.moved` (``to_canvas ← A · to_canvas``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from flexiclip.svg.geometry import curve_bounds, parse_transform
from flexiclip.svg.names import href_id
from flexiclip.svg.style import (
    CssRule,
    declared_properties,
    parse_color,
    parse_length,
    parse_opacity,
)

#: Geometry attributes of each gradient kind with their SVG defaults (in objectBoundingBox units).
GEOMETRY_DEFAULTS: dict[str, dict[str, str]] = {
    "linear": {"x1": "0%", "y1": "0%", "x2": "100%", "y2": "0%"},
    "radial": {"cx": "50%", "cy": "50%", "r": "50%", "fx": "", "fy": "", "fr": "0%"},
}
SPREAD_METHODS = ("pad", "reflect", "repeat")


@dataclass(frozen=True)
class GradientStop:
    """One colour stop.

    Attributes
    ----------
    offset : float
        In [0, 1], non-decreasing along a gradient's stops.
    color : tuple of float
        Straight RGB in [0, 1].
    opacity : float
        ``stop-opacity`` times the colour's own alpha, in [0, 1].
    """

    offset: float
    color: tuple[float, float, float]
    opacity: float


@dataclass(frozen=True)
class Gradient:
    """A resolved ``<linearGradient>`` / ``<radialGradient>`` (``href`` chain followed).

    Attributes
    ----------
    id : str
        The element's id in the source document.
    kind : str
        ``"linear"`` or ``"radial"``.
    stops : tuple of GradientStop
        Possibly empty (the paint is then ``none``); one stop paints a flat colour.
    units : str
        ``"objectBoundingBox"`` (geometry in fractions of the shape's box) or
        ``"userSpaceOnUse"`` (geometry in the referencing element's user units).
    transform : np.ndarray
        ``(3, 3)`` ``gradientTransform`` (identity when absent).
    spread : str
        ``"pad"``, ``"reflect"`` or ``"repeat"``.
    geometry : dict of str to float
        linear: ``x1 y1 x2 y2``; radial: ``cx cy r fx fy fr``; percentages resolved.
    """

    id: str
    kind: str
    stops: tuple[GradientStop, ...]
    units: str
    transform: np.ndarray
    spread: str
    geometry: dict[str, float]


@dataclass(frozen=True)
class GradientPaint:
    """A gradient painting one shape's fill or stroke.

    Attributes
    ----------
    gradient : Gradient
    to_canvas : np.ndarray
        ``(3, 3)`` map from gradient coordinates to canvas pixels (see the module doc).
    opacity : float
        The shape's ``fill-opacity`` / ``stroke-opacity`` (stop opacities not included).
    """

    gradient: Gradient
    to_canvas: np.ndarray
    opacity: float = 1.0

    def moved(self, affine: np.ndarray) -> "GradientPaint":
        """This paint carried by the ``(2, 3)`` (or ``(3, 3)``) affine map of its part."""
        a = np.eye(3)
        a[:2] = np.asarray(affine, dtype=np.float64)[:2]
        return GradientPaint(self.gradient, a @ self.to_canvas, self.opacity)


@dataclass(frozen=True)
class ShapePaint:
    """Gradient paint of one :class:`~flexiclip.svg.shape.SvgShape` (``None`` = flat colour or none).

    The flat ``SvgShape.attributes`` keep the gradient's mean colour as a fallback.
    """

    fill: GradientPaint | None = None
    stroke: GradientPaint | None = None


def _kind(el: ET.Element) -> str | None:
    tag = str(el.tag).rsplit("}", 1)[-1]
    return {"linearGradient": "linear", "radialGradient": "radial"}.get(tag)


def _stops(el: ET.Element, rules: list[CssRule]) -> list[GradientStop]:
    out: list[GradientStop] = []
    last = 0.0
    for st in el:
        if str(st.tag).rsplit("}", 1)[-1] != "stop":
            continue
        decl = declared_properties(dict(st.attrib), "stop", rules)
        off = parse_opacity(st.get("offset", "0")) or 0.0
        last = max(last, off)
        rgba = parse_color(decl.get("stop-color", "black")) or (0.0, 0.0, 0.0, 1.0)
        op = parse_opacity(decl.get("stop-opacity"))
        out.append(GradientStop(last, rgba[:3], rgba[3] * (1.0 if op is None else op)))
    return out


def parse_gradient(
    key: str, ids: Mapping[str, ET.Element], rules: list[CssRule], viewport: tuple[float, float]
) -> Gradient | None:
    """Resolve gradient ``key`` of a document (``None`` when ``key`` is not a gradient).

    Parameters
    ----------
    key : str
        Element id.
    ids : mapping
        Document id → element.
    rules : list of CssRule
        The document's style rules (for ``stop-color`` / ``stop-opacity``).
    viewport : tuple of float
        ``(width, height)`` of the root viewport, the reference of percentages
        in ``userSpaceOnUse`` gradients.
    """
    el = ids.get(key)
    if el is None or _kind(el) is None:
        return None
    kind = _kind(el)
    chain = [el]
    seen = {key}
    while (ref := href_id(chain[-1])) is not None and ref not in seen and ref in ids and _kind(ids[ref]):
        seen.add(ref)
        chain.append(ids[ref])

    def attr(name: str, same_kind: bool = False) -> str | None:
        for g in chain:
            if same_kind and _kind(g) != kind:
                continue
            if g.get(name) is not None:
                return g.get(name)
        return None

    stops: list[GradientStop] = []
    for g in chain:
        stops = _stops(g, rules)
        if stops:
            break
    units = "userSpaceOnUse" if (attr("gradientUnits") or "").strip() == "userSpaceOnUse" else "objectBoundingBox"
    spread = (attr("spreadMethod") or "pad").strip()
    spread = spread if spread in SPREAD_METHODS else "pad"
    vw, vh = viewport
    diag = float(np.sqrt((vw**2 + vh**2) / 2.0))
    geometry: dict[str, float] = {}
    for name, default in GEOMETRY_DEFAULTS[kind].items():
        text = attr(name, same_kind=True)
        ref = 1.0 if units == "objectBoundingBox" else vw if "x" in name else vh if "y" in name else diag
        value = parse_length(text, ref) if text is not None else None
        if value is None and default:
            value = parse_length(default, ref)
        if value is not None:
            geometry[name] = float(value)
    if kind == "radial":
        geometry.setdefault("fx", geometry["cx"])
        geometry.setdefault("fy", geometry["cy"])
    return Gradient(key, kind, tuple(stops), units, parse_transform(attr("gradientTransform")), spread, geometry)


def bbox_map(commands: str, points: np.ndarray) -> np.ndarray | None:
    """``(3, 3)`` map of the unit square onto the fill bounding box of a path (``None`` if flat).

    ``points`` are ``(P, 2)`` in the element's own user units.
    """
    box = curve_bounds(commands, np.asarray(points, dtype=np.float64), samples=256)
    if box is None:
        return None
    w, h = float(box[2] - box[0]), float(box[3] - box[1])
    if not (w > 0 and h > 0):
        return None
    return np.array([[w, 0.0, box[0]], [0.0, h, box[1]], [0.0, 0.0, 1.0]])


def gradient_paint(
    gradient: Gradient, element_to_canvas: np.ndarray, commands: str, local_points: np.ndarray, opacity: float = 1.0
) -> GradientPaint | None:
    """Place ``gradient`` on a shape.

    Parameters
    ----------
    gradient : Gradient
    element_to_canvas : np.ndarray
        ``(3, 3)`` map from the element's user units (its own ``transform``
        included) to canvas pixels.
    commands : str
        The shape's path commands.
    local_points : np.ndarray
        ``(P, 2)`` the shape's points in the element's user units.
    opacity : float
        The shape's fill/stroke opacity.

    Returns
    -------
    GradientPaint or None
        ``None`` when an ``objectBoundingBox`` gradient meets a shape with a
        zero-width or zero-height box (SVG paints nothing then).
    """
    m = np.asarray(element_to_canvas, dtype=np.float64)
    if gradient.units == "objectBoundingBox":
        box = bbox_map(commands, local_points)
        if box is None:
            return None
        m = m @ box
    return GradientPaint(gradient, m @ gradient.transform, float(opacity))
