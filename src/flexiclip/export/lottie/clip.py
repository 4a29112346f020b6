"""SVG clip paths as Lottie layer masks that move with their part.

A shape under an element with ``clip-path="url(#id)"`` (the shape itself or a
group above it; ``userSpaceOnUse`` clip units) gets one Lottie mask per subpath of
the clip's children, all in ``add`` mode (their union is the clip region). The
clip geometry is mapped to the canvas by the referencing element's matrix and the
clip's ``transform``, then moved per frame by the least-squares affine fit of all
the shapes under that element (as the vector frames move it). Only the nearest
clip of a shape is used (nested clips would need intersections of unions);
``clip-rule`` has no equivalent here.

A shape under ``mask="url(#id)"`` (``userSpaceOnUse`` content units) gets a luma
track matte: a hidden matte layer just above it holding the mask's children with
their fill (flat or gradient), moved like the clip. The mask's own region
(``x y width height``) is not applied.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexiclip.svg.canvas import apply_affine
from flexiclip.clipart.svg_geometry import (
    ellipse_commands,
    parse_transform,
    path_commands,
    poly_commands,
    rect_commands,
)
from flexiclip.clipart.paint import gradient_paint, parse_gradient
from flexiclip.clipart.svg_style import (
    declared_properties,
    parse_color,
    parse_declarations,
    parse_length,
    parse_numbers,
)
from flexiclip.export.lottie_paint import drawable_gradient, fill_item, gradient_frames, keyframed, rounded, static
from flexiclip.export.lottie_paths import bezier_topology
from flexiclip.export.shape_affine_fit import shape_affine_fit


@dataclass
class _FillPaint:
    """A ``ShapePaint``-like holder of one fill gradient."""

    fill: Any
    stroke: Any = None


@dataclass
class _MaskChild:
    """What :func:`fill_item` reads of a shape, for a mask's child element."""

    attributes: dict[str, str]
    paint: _FillPaint | None = None


def _local(el: ET.Element) -> str:
    return str(el.tag).rsplit("}", 1)[-1]


def _geometry(el: ET.Element) -> tuple[str, np.ndarray] | None:
    """Commands and ``(P, 2)`` points of a clip child in its own user units (``None``: not drawable)."""
    tag = _local(el)

    def num(key: str) -> float:
        return parse_length(el.get(key), 100.0) or 0.0

    if tag == "path":
        cmds, pts = path_commands(el.get("d", ""))
    elif tag == "rect":
        rx = parse_length(el.get("rx"), 100.0)
        ry = parse_length(el.get("ry"), 100.0)
        rx = rx if rx is not None else (ry or 0.0)
        cmds, pts = rect_commands(num("x"), num("y"), num("width"), num("height"), rx, ry if ry is not None else rx)
    elif tag in ("circle", "ellipse"):
        rx = num("r") if tag == "circle" else num("rx")
        ry = num("r") if tag == "circle" else num("ry")
        cmds, pts = ellipse_commands(num("cx"), num("cy"), rx, ry)
    elif tag in ("polygon", "polyline"):
        cmds, pts = poly_commands(parse_numbers(el.get("points")), closed=tag == "polygon")
    else:
        return None
    arr = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    return (cmds, arr) if len(arr) else None


class ClipIndex:
    """The clip paths of a source document (``flexiclip.clipart.svg_source.SvgSource``)."""

    def __init__(self, source: Any) -> None:
        self.source = source
        self.ids = {el.get("id"): el for el in source.root.iter() if el.get("id")}
        self.parent = {id(c): p for p in source.root.iter() for c in p}
        self.under: dict[int, list[int]] = {}
        for k, el in enumerate(source.elements):
            node = el
            while node is not None:
                self.under.setdefault(id(node), []).append(k)
                node = self.parent.get(id(node))

    def clip_of(self, k: int, prop: str = "clip-path") -> tuple[ET.Element, ET.Element] | None:
        """(referencing element, ``<clipPath>`` / ``<mask>``) nearest to shape ``k``, if any."""
        tag, units = ("clipPath", "clipPathUnits") if prop == "clip-path" else ("mask", "maskContentUnits")
        node = self.source.elements[k]
        while node is not None:
            style = parse_declarations(node.get("style", ""))
            ref = (style.get(prop) or node.get(prop) or "").strip()
            if ref.startswith("url(") and ref.endswith(")"):
                target = self.ids.get(ref[4:-1].strip().strip("'\"").lstrip("#"))
                if (target is not None and _local(target) == tag
                        and (target.get(units) or "").strip() != "objectBoundingBox"
                        and id(node) in self.source.element_matrices):
                    return node, target
            node = self.parent.get(id(node))
        return None

    def _fit(self, node: ET.Element, shapes: list, points: list[np.ndarray]) -> np.ndarray | None:
        ks = self.under[id(node)]
        rest = np.concatenate([np.asarray(shapes[j].points, dtype=np.float64) for j in ks])
        if len(rest) == 0:
            return None
        return shape_affine_fit(rest, np.concatenate([points[j] for j in ks], axis=-2))  # (N, 2, 3)

    def matte(self, k: int, shapes: list, points: list[np.ndarray], precision: int) -> list[dict[str, Any]]:
        """Shape items of the luma matte of shape ``k`` (empty without a usable mask)."""
        found = self.clip_of(k, "mask")
        if found is None:
            return []
        node, mask = found
        fit = self._fit(node, shapes, points)
        if fit is None:
            return []
        m = self.source.element_matrices[id(node)]
        a = np.tile(np.eye(3), (len(fit), 1, 1))
        a[:, :2] = fit
        items: list[dict[str, Any]] = []
        for child in mask:
            geo = _geometry(child)
            if geo is None:
                continue
            cmds, pts = geo
            to_canvas = m @ parse_transform(child.get("transform"))
            canvas = apply_affine(to_canvas, pts)
            frames = np.einsum("nij,pj->npi", fit[:, :, :2], canvas) + fit[:, None, :, 2]
            declared = declared_properties(dict(child.attrib), _local(child), self.source.rules)
            fill = (declared.get("fill") or "black").strip()
            child_paint = _MaskChild({"fill": fill if parse_color(fill) else "none",
                                      "fill-opacity": declared.get("fill-opacity", "1")})
            geometry = None
            if fill.startswith("url("):
                grad = parse_gradient(fill[4:].split(")")[0].strip().strip("'\"").lstrip("#"), self.ids,
                                      self.source.rules, (100.0, 100.0))
                paint = gradient_paint(grad, to_canvas, cmds, pts) if grad is not None else None
                if paint is not None:
                    maps = a @ paint.to_canvas
                    if drawable_gradient(paint, maps):
                        child_paint.paint = _FillPaint(paint)
                        geometry = gradient_frames(paint, maps, allow_group=False)
            item = fill_item(child_paint, geometry, precision)
            if item is None:
                continue
            paths = []
            for j, sub in enumerate(bezier_topology(cmds, canvas)):
                v, tin, tout = (rounded(x, precision) for x in sub.evaluate(frames))
                paths.append({"ty": "sh", "nm": f"mask path {j}", "ks": keyframed(
                    [{"c": sub.closed, "v": v[f], "i": tin[f], "o": tout[f]} for f in range(len(v))], wrap=True)})
            items.append({"ty": "gr", "nm": "mask child", "it": paths + [item, {
                "ty": "tr", "a": static([0, 0]), "p": static([0, 0]), "s": static([100, 100]), "r": static(0),
                "o": static(100)}]})
        return items[::-1]  # Lottie lists the top item first

    def masks(self, k: int, shapes: list, points: list[np.ndarray], precision: int) -> list[dict[str, Any]]:
        """Lottie masks of shape ``k`` (empty without a clip); ``points[j]`` is ``(N, P_j, 2)``."""
        found = self.clip_of(k)
        if found is None:
            return []
        node, clip = found
        fit = self._fit(node, shapes, points)
        if fit is None:
            return []
        m = self.source.element_matrices[id(node)] @ parse_transform(clip.get("transform"))
        out = []
        for child in clip:
            geo = _geometry(child)
            if geo is None or (child.get("display") or "").strip() == "none":
                continue
            cmds, pts = geo
            canvas = apply_affine(m @ parse_transform(child.get("transform")), pts)
            frames = np.einsum("nij,pj->npi", fit[:, :, :2], canvas) + fit[:, None, :, 2]
            for sub in bezier_topology(cmds, canvas):
                v, tin, tout = (rounded(x, precision) for x in sub.evaluate(frames))
                # a clip region is a filled area: close every subpath
                beziers = [{"c": True, "v": v[f], "i": tin[f], "o": tout[f]} for f in range(len(v))]
                out.append({"nm": f"clip {clip.get('id', '')}", "mode": "a", "inv": False,
                            "pt": keyframed(beziers, wrap=True), "o": static(100), "x": static(0)})
        return out
