"""Vector frames that keep the source document's paint.

Each frame is the clipart's own (sanitised) document with every drawn shape's
geometry replaced by its moved points, written back in the element's own user
units, so groups, ``<defs>``, gradients, filters, masks, clip paths, opacity,
strokes and embedded images are kept as they are. Paint that lives in user
space moves with its part through the least-squares affine fit of the part's
deformation (:func:`shape_affine_fit`):

- a gradient of a moved shape gets a per-shape copy in ``userSpaceOnUse``
  units whose ``gradientTransform`` is ``M⁻¹ · A · to_canvas`` (``M`` the
  element's user units → canvas, ``A`` the fit, ``to_canvas`` from
  :class:`~flexiclip.svg.paint.GradientPaint`);
- a clip path or mask of a moved element (shape or group) gets a copy moved by
  ``M⁻¹ · A · M``, ``A`` fitted over all the shapes under the element; a
  filter (or mask) region in user units is replaced by the box of the moved
  region (in the animated SVG, of its union over the frames), so a part never
  leaves its filter region;
- a filtered element whose part moves gets a per-frame ``transform`` moving its
  whole user space by the fit, so filter effects (a shadow's offset, a blur)
  move with it (:mod:`flexiclip.export.svg.filter_motion`).

At the rest pose every fit is the identity (to ``filter_motion.IDENTITY_TOL``) and the
frame is the original document: resvg renders it as it renders the original.
"""

from __future__ import annotations

import copy
import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from flexiclip.export.shape_affine_fit import homogeneous, shape_affine_fit
from flexiclip.export.svg.filter_motion import filter_frames
from flexiclip.export.svg.filter_motion import is_moved as _moved
from flexiclip.svg.canvas import apply_affine
from flexiclip.svg.geometry import parse_transform
from flexiclip.svg.names import SVG_NS, local_tag
from flexiclip.svg.paint import Gradient
from flexiclip.svg.shape import SvgShape
from flexiclip.svg.source import SvgSource
from flexiclip.svg.style import (
    INHERITED,
    declared_properties,
    hex_color,
    parse_declarations,
    parse_length,
    url_id,
)
from flexiclip.svg.write import path_data

_GEOMETRY_ATTRS = ("x", "y", "width", "height", "rx", "ry", "cx", "cy", "r", "x1", "y1", "x2", "y2", "points",
                   "pathLength")
_REFERENCES = ("clip-path", "mask", "filter")
#: Attribute saying that a referenced element's content / region is in user units (moved), per tag.
_USER_UNITS = {"clipPath": ("clipPathUnits", "userSpaceOnUse"), "mask": ("maskContentUnits", "userSpaceOnUse"),
               "filter": ("filterUnits", "objectBoundingBox")}


def matrix_text(m: np.ndarray) -> str:
    """SVG ``matrix(a b c d e f)`` of a ``(3, 3)`` (or ``(2, 3)``) affine map."""
    entries = (m[0, 0], m[1, 0], m[0, 1], m[1, 1], m[0, 2], m[1, 2])
    return "matrix(" + " ".join(f"{float(v):.10g}" for v in entries) + ")"


def _set_style(el: ET.Element, key: str, value: str) -> None:
    el.set("style", (el.get("style", "").rstrip().rstrip(";") + f";{key}:{value}").lstrip(";"))


def gradient_element(gradient: Gradient, matrix: np.ndarray, new_id: str) -> ET.Element:
    """A standalone ``userSpaceOnUse`` copy of ``gradient`` placed by ``matrix`` (``(3, 3)``)."""
    tag = "linearGradient" if gradient.kind == "linear" else "radialGradient"
    attrs = {"id": new_id, "gradientUnits": "userSpaceOnUse", "gradientTransform": matrix_text(matrix),
             "spreadMethod": gradient.spread}
    attrs.update({k: f"{v:.10g}" for k, v in gradient.geometry.items()})
    el = ET.Element(f"{{{SVG_NS}}}{tag}", attrs)
    for st in gradient.stops:
        ET.SubElement(el, f"{{{SVG_NS}}}stop", {"offset": f"{st.offset:.6g}", "stop-color": hex_color(st.color),
                                                 "stop-opacity": f"{st.opacity:.6g}"})
    return el


@dataclass
class MovedPaint:
    """A per-frame copy of a paint server or clip/mask.

    Attributes
    ----------
    new_id : str
        Id of the copy.
    host : int
        ``id()`` of the source element whose property now points at the copy.
    prop : str
        ``fill``, ``stroke``, ``clip-path``, ``mask``, ``filter``, or
        ``transform`` (the host itself moves, e.g. an ``<image>``; no copy).
    matrices : np.ndarray
        ``(N, 3, 3)`` per frame: the copy's transform (gradient: ``gradientTransform``;
        clip path: its ``transform``; mask: its content group's transform).
    template : Element or None
        The source ``<clipPath>`` / ``<mask>`` copied (``None`` for gradients).
    gradient : Gradient or None
    """

    new_id: str
    host: int
    prop: str
    matrices: np.ndarray
    template: ET.Element | None = None
    gradient: Gradient | None = None


@dataclass
class PaintPlan:
    """What every frame changes in the source document.

    Attributes
    ----------
    d : list of list of str
        ``d[k][f]``: path data of shape ``k`` in frame ``f``, in the element's user units.
    moved : list of MovedPaint
    unclipped : list of int
        ``id()`` of nested ``<svg>`` elements whose content moves: their
        viewport no longer clips (``overflow: visible``), it would cut the part.
    """

    d: list[list[str]]
    moved: list[MovedPaint] = field(default_factory=list)
    unclipped: list[int] = field(default_factory=list)


def _fresh_id(base: str, taken: set[str]) -> str:
    i = 0
    while f"{base}-f{i}" in taken:
        i += 1
    taken.add(f"{base}-f{i}")
    return f"{base}-f{i}"


def plan_paint(source: SvgSource, shapes: Sequence[SvgShape], points: Sequence[np.ndarray],
               precision: int = 5, mesh_vertices: tuple[np.ndarray, np.ndarray] | None = None) -> PaintPlan:
    """Per-frame geometry and moved paint.

    Parameters
    ----------
    source : SvgSource
        The clipart's source document (its ``elements`` match ``shapes``).
    shapes : sequence of SvgShape
        The clipart's shapes (rest points, paint).
    points : sequence of np.ndarray
        ``(N, P_k, 2)`` moved canvas points of shape ``k`` per frame.
    precision : int
        Decimal places in canvas pixels (more are written when the element's
        user units are larger than a pixel).
    mesh_vertices : tuple of np.ndarray, optional
        ``(V, 2)`` rest and ``(N, V, 2)`` moved mesh vertices: embedded
        ``<image>`` elements then move by the affine fit of the vertices over them.
    """
    if len(shapes) != len(source.elements):
        raise ValueError(f"the source document draws {len(source.elements)} shapes, got {len(shapes)}")
    taken = {el.get("id", "") for el in source.root.iter()}
    d: list[list[str]] = []
    plan = PaintPlan(d=d)
    pre, hosts = filter_frames(source, shapes, points)
    plan.moved.extend(MovedPaint("", key, "transform", t) for key, t in hosts)
    for k, shape in enumerate(shapes):
        pts = np.asarray(points[k], dtype=np.float64)
        m = source.matrices[k]
        if not abs(float(np.linalg.det(m[:2, :2]))) > 1e-12:  # a collapsed element draws nothing: left as is
            d.append([])
            continue
        b = pre.get(id(source.elements[k]))  # a filtered ancestor's moved user space, per frame
        inv = np.linalg.inv(m if b is None else b @ m)
        digits = precision + max(0, math.ceil(math.log10(max(1.0, math.sqrt(abs(np.linalg.det(m[:2, :2])))))))
        d.append([path_data(shape.commands, apply_affine(inv if b is None else inv[f], p), digits)
                  for f, p in enumerate(pts)])
        n = pts.shape[0]
        fit = (shape_affine_fit(shape.points, pts) if len(shape.points) else np.broadcast_to(np.eye(3)[:2], (n, 2, 3)))
        a = homogeneous(fit)
        if shape.paint is None or (b is None and not any(_moved(x) for x in a)):
            continue
        for prop in ("fill", "stroke"):
            gp = getattr(shape.paint, prop)
            if gp is not None:
                plan.moved.append(MovedPaint(_fresh_id(gp.gradient.id, taken), id(source.elements[k]), prop,
                                             inv @ a @ gp.to_canvas, gradient=gp.gradient))
    _plan_references(source, shapes, points, taken, plan, pre)
    if mesh_vertices is not None:
        _plan_images(source, mesh_vertices[0], mesh_vertices[1], plan, pre)
    return plan


def _plan_images(source: SvgSource, rest: np.ndarray, frames: np.ndarray, plan: PaintPlan,
                 pre: dict[int, np.ndarray]) -> None:
    """Embedded images move by the affine fit of the mesh vertices lying over them."""
    for el in source.root.iter():
        if local_tag(el) != "image" or id(el) not in source.element_matrices:
            continue
        m = source.element_matrices[id(el)]
        x, y = parse_length(el.get("x"), 0.0) or 0.0, parse_length(el.get("y"), 0.0) or 0.0
        w, h = parse_length(el.get("width"), 0.0), parse_length(el.get("height"), 0.0)
        if not (w and h and abs(float(np.linalg.det(m[:2, :2]))) > 1e-12):
            continue
        local = apply_affine(np.linalg.inv(m), rest)  # the vertices in the image's own frame
        inside = ((local[:, 0] > min(x, x + w)) & (local[:, 0] < max(x, x + w))
                  & (local[:, 1] > min(y, y + h)) & (local[:, 1] < max(y, y + h)))
        if inside.sum() < 3:
            continue
        a = homogeneous(shape_affine_fit(rest[inside], frames[:, inside]))
        if not any(_moved(x) for x in a):
            continue
        own = parse_transform(el.get("transform"))
        parent = m @ np.linalg.inv(own)
        b = pre.get(id(el))
        plan.moved.append(MovedPaint("", id(el), "transform",
                                     np.linalg.inv(parent if b is None else b @ parent) @ a @ m))


def _plan_references(source: SvgSource, shapes: Sequence[SvgShape], points: Sequence[np.ndarray],
                     taken: set[str], plan: PaintPlan, pre: dict[int, np.ndarray]) -> None:
    """Moved copies of the clip paths and masks of drawn elements whose shapes moved.

    ``pre``: the moved user spaces of :func:`~flexiclip.export.svg.filter_motion.filter_frames`.
    """
    ids = {el.get("id"): el for el in source.root.iter() if el.get("id")}
    under = source.shapes_under()
    for el in source.root.iter():
        ks = under.get(id(el))
        if not ks or id(el) not in source.element_matrices:
            continue
        if local_tag(el) == "svg" and el is not source.root:
            rest = np.concatenate([shapes[k].points for k in ks])
            moved = np.concatenate([np.asarray(points[k], dtype=np.float64) for k in ks], axis=-2)
            if len(rest) and any(_moved(x) for x in homogeneous(shape_affine_fit(rest, moved))):
                plan.unclipped.append(id(el))
        style = parse_declarations(el.get("style", ""))
        for prop in _REFERENCES:
            ref = url_id(style.get(prop, el.get(prop)))
            target = ids.get(ref) if ref else None
            if ref is None or target is None:
                continue
            tag = local_tag(target)
            if tag not in _USER_UNITS:
                continue
            units, default = _USER_UNITS[tag]
            if (target.get(units) or default).strip() != "userSpaceOnUse":
                continue
            rest = np.concatenate([shapes[k].points for k in ks])
            if len(rest) == 0:
                continue
            moved = np.concatenate([np.asarray(points[k], dtype=np.float64) for k in ks], axis=-2)
            a = homogeneous(shape_affine_fit(rest, moved))
            m = source.element_matrices[id(el)]
            b = pre.get(id(el))
            local = np.linalg.inv(m if b is None else b @ m) @ a @ m  # b @ m: the element's space already moved
            if not any(_moved(x) for x in local):
                continue
            if tag == "clipPath":
                local = local @ parse_transform(target.get("transform"))
            plan.moved.append(MovedPaint(_fresh_id(ref, taken), id(el), prop, local, template=target))


def _as_path(el: ET.Element, d: str, rules: list) -> None:
    """Turn a drawable element into a ``<path>`` with data ``d``, its cascaded style kept."""
    tag = local_tag(el)
    if tag != "path":
        declared = declared_properties(dict(el.attrib), tag or "", rules)
        for key, value in parse_declarations(el.get("style", "")).items():  # filter, clip-path, mask, ...
            declared.setdefault(key, value)
        declared.pop("transform", None)
        for rule in rules:  # rules for <path> must not start to apply to the former <rect>/<circle>/...
            if rule.tag == "path":
                declared.update({k: "inherit" for k in rule.declarations if k in INHERITED and k not in declared})
        style = ";".join(f"{k}:{v}" for k, v in declared.items())
        for key in _GEOMETRY_ATTRS:
            el.attrib.pop(key, None)
        el.tag = f"{{{SVG_NS}}}path"
        if style:
            el.set("style", style)
    el.set("d", d)


def _move_region(el: ET.Element, matrices: np.ndarray) -> None:
    """Replace a user-unit ``x y width height`` region by the box holding it moved by every matrix."""
    x, y = parse_length(el.get("x"), 0.0), parse_length(el.get("y"), 0.0)
    w, h = parse_length(el.get("width"), 0.0), parse_length(el.get("height"), 0.0)
    if x is None or y is None or w is None or h is None:
        return
    corners = np.array([[x, y], [x + w, y], [x, y + h], [x + w, y + h]], dtype=np.float64)
    c = np.concatenate([apply_affine(m, corners) for m in matrices])
    lo, hi = c.min(axis=0), c.max(axis=0)
    for key, v in zip(("x", "y", "width", "height"), (lo[0], lo[1], hi[0] - lo[0], hi[1] - lo[1])):
        el.set(key, f"{v:.10g}")


def _moved_element(mp: MovedPaint, frame: int, all_frames: bool = False) -> ET.Element:
    """The copy of ``mp`` for ``frame`` (regions over every frame when ``all_frames``)."""
    m = mp.matrices[frame]
    region = mp.matrices if all_frames else mp.matrices[frame:frame + 1]
    if mp.gradient is not None:
        return gradient_element(mp.gradient, m, mp.new_id)
    if mp.template is None:
        raise ValueError(f"moved paint {mp.new_id} has neither a gradient nor a template")
    el = copy.deepcopy(mp.template)
    el.set("id", mp.new_id)
    tag = local_tag(el)
    if tag == "clipPath":
        el.set("transform", matrix_text(m))
        return el
    if tag == "filter":
        _move_region(el, region)
        return el
    group = ET.Element(f"{{{SVG_NS}}}g", {"transform": matrix_text(m)})
    group.extend(list(el))
    for c in list(el):
        el.remove(c)
    el.append(group)
    if (el.get("maskUnits") or "").strip() == "userSpaceOnUse":
        _move_region(el, region)
    return el


def frame_root(source: SvgSource, plan: PaintPlan, frame: int,
               all_frames: bool = False) -> tuple[ET.Element, dict[int, ET.Element]]:
    """The document of one frame, and ``id(source element) → its copy`` in it.

    ``all_frames``: filter and mask regions hold the part in every frame (for animation).
    """
    root = copy.deepcopy(source.root)
    twins = dict(zip((id(e) for e in source.root.iter()), root.iter()))
    for k, el in enumerate(source.elements):
        if plan.d[k]:
            _as_path(twins[id(el)], plan.d[k][frame], source.rules)
    for key in plan.unclipped:
        _set_style(twins[key], "overflow", "visible")
    if plan.moved:
        defs = ET.SubElement(root, f"{{{SVG_NS}}}defs")
        for mp in plan.moved:
            if mp.prop == "transform":  # an element moved as a whole
                twins[mp.host].set("transform", matrix_text(mp.matrices[frame]))
                twins[mp.host].attrib.pop("transform-origin", None)  # the matrix is the whole transform
                continue
            defs.append(_moved_element(mp, frame, all_frames))
            _set_style(twins[mp.host], mp.prop, f"url(#{mp.new_id})")
    return root, twins

