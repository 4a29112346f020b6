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

from flexiclip.export.lottie.paint import (
    drawable_gradient,
    fill_item,
    gradient_frames,
    static,
    static_transform,
)
from flexiclip.export.lottie.paths import bezier_topology, path_item, path_property
from flexiclip.export.shape_affine_fit import homogeneous, shape_affine_fit
from flexiclip.svg.canvas import apply_affine
from flexiclip.svg.geometry import (
    ellipse_commands,
    parse_transform,
    path_commands,
    poly_commands,
    rect_commands,
)
from flexiclip.svg.paint import ShapePaint, gradient_paint, parse_gradient
from flexiclip.svg.shape import SvgShape
from flexiclip.svg.source import SvgSource
from flexiclip.svg.style import (
    declared_properties,
    parse_color,
    parse_declarations,
    parse_length,
    parse_numbers,
    url_id,
)


@dataclass
class _MaskChild:
    """What :func:`fill_item` reads of a shape, for a mask's child element."""

    attributes: dict[str, str]
    paint: ShapePaint | None = None


def _local(el: ET.Element) -> str:
    return str(el.tag).rsplit("}", 1)[-1]


def _moved(fit: np.ndarray, canvas: np.ndarray) -> np.ndarray:
    """``(P, 2)`` canvas points moved by each ``(N, 2, 3)`` fit → ``(N, P, 2)``."""
    return np.einsum("nij,pj->npi", fit[:, :, :2], canvas) + fit[:, None, :, 2]


def _geometry(el: ET.Element) -> tuple[str, np.ndarray] | None:
    """Commands and ``(P, 2)`` points of a clip child in its own user units (``None``: not drawable).

    ``path``, ``rect``, ``circle``, ``ellipse``, ``polygon`` (closed) and ``polyline`` (open),
    with or without the SVG namespace; lengths as :func:`~flexiclip.svg.style.parse_length`
    reads them (``%`` of 100 user units), missing ones 0; a rectangle given one corner
    radius uses it for both. Other elements, and shapes with no points, are not drawable.
    """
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
    """The clip paths and masks of a source document."""

    def __init__(self, source: SvgSource) -> None:
        self.source = source
        self.ids = {key: el for el in source.root.iter() if (key := el.get("id"))}
        self.parent = source.parents()
        self.under = source.shapes_under(self.parent)

    def clip_of(self, k: int, prop: str = "clip-path") -> tuple[ET.Element, ET.Element] | None:
        """(referencing element, ``<clipPath>`` / ``<mask>``) nearest to shape ``k``, if any."""
        tag, units = ("clipPath", "clipPathUnits") if prop == "clip-path" else ("mask", "maskContentUnits")
        node: ET.Element | None = self.source.elements[k]
        while node is not None:
            style = parse_declarations(node.get("style", ""))
            key = url_id(style.get(prop) or node.get(prop))
            if key is not None:
                target = self.ids.get(key)
                if (target is not None and _local(target) == tag
                        and (target.get(units) or "").strip() != "objectBoundingBox"
                        and id(node) in self.source.element_matrices):
                    return node, target
            node = self.parent.get(id(node))
        return None

    def _moving_clip(self, k: int, prop: str, shapes: list[SvgShape],
                     points: list[np.ndarray]) -> tuple[ET.Element, ET.Element, np.ndarray] | None:
        """(referencing element, clip / mask, ``(N, 2, 3)`` fit of the shapes under it) of shape ``k``."""
        found = self.clip_of(k, prop)
        if found is None:
            return None
        node, target = found
        ks = self.under[id(node)]
        rest = np.concatenate([np.asarray(shapes[j].points, dtype=np.float64) for j in ks])
        if len(rest) == 0:
            return None
        return node, target, shape_affine_fit(rest, np.concatenate([points[j] for j in ks], axis=-2))

    def matte(self, k: int, shapes: list[SvgShape], points: list[np.ndarray], precision: int) -> list[dict[str, Any]]:
        """Shape items of the luma matte of shape ``k`` (empty without a usable mask)."""
        found = self._moving_clip(k, "mask", shapes, points)
        if found is None:
            return []
        node, mask, fit = found
        m = self.source.element_matrices[id(node)]
        a = homogeneous(fit)
        items: list[dict[str, Any]] = []
        for child in mask:
            geo = _geometry(child)
            if geo is None:
                continue
            cmds, pts = geo
            to_canvas = m @ parse_transform(child.get("transform"))
            canvas = apply_affine(to_canvas, pts)
            frames = _moved(fit, canvas)
            declared = declared_properties(dict(child.attrib), _local(child), self.source.rules)
            fill = (declared.get("fill") or "black").strip()
            child_paint = _MaskChild({"fill": fill if parse_color(fill) else "none",
                                      "fill-opacity": declared.get("fill-opacity", "1")})
            geometry, key = None, url_id(fill)
            if key is not None:
                grad = parse_gradient(key, self.ids, self.source.rules, (100.0, 100.0))
                paint = gradient_paint(grad, to_canvas, cmds, pts) if grad is not None else None
                if paint is not None:
                    maps = a @ paint.to_canvas
                    if drawable_gradient(paint, maps):
                        child_paint.paint = ShapePaint(fill=paint)
                        geometry = gradient_frames(paint, maps, allow_group=False)
            item = fill_item(child_paint, geometry, precision)
            if item is None:
                continue
            paths = [path_item(sub, frames, precision, f"mask path {j}")
                     for j, sub in enumerate(bezier_topology(cmds, canvas))]
            items.append({"ty": "gr", "nm": "mask child", "it": paths + [item, {"ty": "tr", **static_transform()}]})
        return items[::-1]  # Lottie lists the top item first

    def masks(self, k: int, shapes: list[SvgShape], points: list[np.ndarray], precision: int) -> list[dict[str, Any]]:
        """Lottie masks of shape ``k`` (empty without a clip); ``points[j]`` is ``(N, P_j, 2)``."""
        found = self._moving_clip(k, "clip-path", shapes, points)
        if found is None:
            return []
        node, clip, fit = found
        m = self.source.element_matrices[id(node)] @ parse_transform(clip.get("transform"))
        out = []
        for child in clip:
            geo = _geometry(child)
            if geo is None or (child.get("display") or "").strip() == "none":
                continue
            cmds, pts = geo
            canvas = apply_affine(m @ parse_transform(child.get("transform")), pts)
            frames = _moved(fit, canvas)
            for sub in bezier_topology(cmds, canvas):  # a clip region is a filled area: every subpath closed
                out.append({"nm": f"clip {clip.get('id', '')}", "mode": "a", "inv": False,
                            "pt": path_property(sub, frames, precision, closed=True), "o": static(100),
                            "x": static(0)})
        return out
