"""SVG clip paths as Lottie layer masks that move with their part.

A shape under an element with ``clip-path="url(#id)"`` (the shape itself or a
group above it; ``userSpaceOnUse`` clip units) gets one Lottie mask per subpath of
the clip's children, all in ``add`` mode (their union is the clip region). The
clip geometry is mapped to the canvas by the referencing element's matrix and the
clip's ``transform``, then moved per frame by the least-squares affine fit of all
the shapes under that element (as the vector frames move it). Only the nearest
clip of a shape is used (nested clips would need intersections of unions);
``clip-rule`` and masks (``mask=``, luminance) have no equivalent here.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

import numpy as np

from flexiclip.clipart.canvas import apply_affine
from flexiclip.clipart.svg_geometry import (
    ellipse_commands,
    parse_transform,
    path_commands,
    poly_commands,
    rect_commands,
)
from flexiclip.clipart.svg_style import parse_declarations, parse_length, parse_numbers
from flexiclip.export.lottie_paint import keyframed, rounded, static
from flexiclip.export.lottie_paths import bezier_topology
from flexiclip.export.shape_affine_fit import shape_affine_fit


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

    def clip_of(self, k: int) -> tuple[ET.Element, ET.Element] | None:
        """(referencing element, ``<clipPath>``) nearest to shape ``k``, if any."""
        node = self.source.elements[k]
        while node is not None:
            style = parse_declarations(node.get("style", ""))
            ref = (style.get("clip-path") or node.get("clip-path") or "").strip()
            if ref.startswith("url(") and ref.endswith(")"):
                target = self.ids.get(ref[4:-1].strip().strip("'\"").lstrip("#"))
                if (target is not None and _local(target) == "clipPath"
                        and (target.get("clipPathUnits") or "").strip() != "objectBoundingBox"
                        and id(node) in self.source.element_matrices):
                    return node, target
            node = self.parent.get(id(node))
        return None

    def masks(self, k: int, shapes: list, points: list[np.ndarray], precision: int) -> list[dict[str, Any]]:
        """Lottie masks of shape ``k`` (empty without a clip); ``points[j]`` is ``(N, P_j, 2)``."""
        found = self.clip_of(k)
        if found is None:
            return []
        node, clip = found
        ks = self.under[id(node)]
        rest = np.concatenate([np.asarray(shapes[j].points, dtype=np.float64) for j in ks])
        if len(rest) == 0:
            return []
        moved = np.concatenate([points[j] for j in ks], axis=-2)
        fit = shape_affine_fit(rest, moved)  # (N, 2, 3)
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
