"""SMIL animation of a :class:`~flexiclip.export.svg_paint.PaintPlan`: paths morph, moved paint transforms."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from flexiclip.clipart.svg_source import SVG_NS, SvgSource, local_tag
from flexiclip.export.svg_paint import PaintPlan


def decompose_affine(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(N, 3, 3)`` affine maps as ``translate(t) · rotate(θ) · skewX(φ) · scale(s)``.

    Returns
    -------
    tuple of np.ndarray
        ``t`` ``(N, 2)``, ``θ`` ``(N,)`` degrees (unwrapped across frames),
        ``φ`` ``(N,)`` degrees, ``s`` ``(N, 2)``; composing them gives ``m`` back
        (a reflection shows as a negative ``s_y``).
    """
    m = np.asarray(m, dtype=np.float64)
    a, b, c, dd = m[:, 0, 0], m[:, 1, 0], m[:, 0, 1], m[:, 1, 1]
    theta = np.unwrap(np.arctan2(b, a))
    sx = np.hypot(a, b)
    cos, sin = np.cos(theta), np.sin(theta)
    u01 = cos * c + sin * dd
    sy = -sin * c + cos * dd
    safe = np.where(np.abs(sy) > 1e-12, sy, 1e-12)
    phi = np.degrees(np.arctan(u01 / safe))
    return m[:, :2, 2], np.degrees(theta), phi, np.stack([sx, sy], axis=1)


def affine_animations(matrices: np.ndarray, attribute: str, dur: str, calc_mode: str) -> list[ET.Element]:
    """``<animateTransform>`` elements playing ``(N, 3, 3)`` matrices on ``attribute``.

    The first replaces the attribute's value, the next three add to it, so
    the animated value is ``translate · rotate · skewX · scale`` per frame;
    with ``calc_mode="linear"`` the first frame closes the loop.
    """
    t, theta, phi, s = decompose_affine(matrices)
    parts = [
        ("translate", [f"{x:.6g} {y:.6g}" for x, y in t]),
        ("rotate", [f"{v:.6g}" for v in theta]),
        ("skewX", [f"{v:.6g}" for v in phi]),
        ("scale", [f"{x:.8g} {y:.8g}" for x, y in s]),
    ]
    out = []
    for i, (kind, values) in enumerate(parts):
        if calc_mode == "linear":
            values = values + values[:1]
        out.append(ET.Element(f"{{{SVG_NS}}}animateTransform", {
            "attributeName": attribute, "type": kind, "values": ";".join(values), "dur": dur, "begin": "0s",
            "repeatCount": "indefinite", "calcMode": calc_mode, "additive": "replace" if i == 0 else "sum",
        }))
    return out


def animate_plan(root: ET.Element, twins: dict[int, ET.Element], source: SvgSource, plan: PaintPlan,
                 dur: str, calc_mode: str) -> None:
    """Add SMIL animation of every frame of ``plan`` to frame 0's document ``root``, in place."""
    for k, el in enumerate(source.elements):
        ds = plan.d[k]
        if all(x == ds[0] for x in ds):  # also a collapsed element (no data)
            continue
        values = ds + ds[:1] if calc_mode == "linear" else ds
        twins[id(el)].append(ET.Element(f"{{{SVG_NS}}}animate", {
            "attributeName": "d", "values": ";".join(values), "dur": dur, "begin": "0s",
            "repeatCount": "indefinite", "calcMode": calc_mode}))
    by_id = {el.get("id"): el for el in root.iter() if el.get("id")}
    for mp in plan.moved:
        if mp.prop == "transform":
            twins[mp.host].extend(affine_animations(mp.matrices, "transform", dur, calc_mode))
            continue
        el = by_id[mp.new_id]
        if mp.gradient is not None:
            el.extend(affine_animations(mp.matrices, "gradientTransform", dur, calc_mode))
        elif local_tag(el) == "clipPath":
            el.extend(affine_animations(mp.matrices, "transform", dur, calc_mode))
        elif local_tag(el) == "mask":
            el[0].extend(affine_animations(mp.matrices, "transform", dur, calc_mode))
