"""Lottie paint items of one shape: flat fills/strokes and gradients that move with their part.

A gradient paint (``shape.paint.fill`` / ``.stroke``, see ``flexiclip.svg.paint``)
carries ``to_canvas``, the ``(3, 3)`` map from the gradient's own coordinates to canvas
pixels at rest. Each frame ``k`` moves it by the least-squares affine map ``A_k`` of
the shape's points (:func:`flexiclip.export.shape_affine_fit.shape_affine_fit`), as
the vector frames do: ``M_k = A_k · to_canvas = [L | b]``.

* Linear (exact for any affine ``M``): the colour parameter
  ``t(p) = ((M⁻¹p − p1) · d) / |d|²`` with ``d = p2 − p1`` is Lottie's
  ``((p − s) · (e − s)) / |e − s|²`` for ``s = M p1`` and ``e − s = w / |w|²``,
  ``w = L⁻ᵀ d / |d|²``.
* Radial: Lottie's radial gradients are circles. With ``L = U diag(σ1, σ2) Vᵀ``
  (SVD, ``det U > 0``) the SVG circle ``(c, r)`` is the circle ``(σ1 Vᵀ c, σ1 r)``
  seen through the map ``G = [U diag(1, σ2/σ1) | b]``. When ``σ2 ≈ σ1`` for every
  frame (a similarity) the fill is written directly on the canvas; otherwise the
  fill goes in a group whose transform is ``G`` (rotation, scale, position keyframed
  per frame) and whose paths are the shape's paths mapped by ``G⁻¹``. The focal point
  becomes Lottie's highlight (length ``|f − c| / r`` in %, angle); ``fr`` (focal
  radius) and ``spreadMethod`` reflect/repeat have no Lottie equivalent (pad is used).
  Radial *strokes* use the similarity part only (circle of radius ``r √|det L|``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexiclip.svg.style import parse_color, parse_numbers

_LINECAP = {"butt": 1, "round": 2, "square": 3}
_LINEJOIN = {"miter": 1, "miter-clip": 1, "arcs": 1, "round": 2, "bevel": 3}
LINEAR_IN = {"x": [1], "y": [1]}
LINEAR_OUT = {"x": [0], "y": [0]}
#: Relative anisotropy ``|σ2/σ1 − 1|`` below which a radial gradient is drawn as a plain circle.
ISOTROPY_TOLERANCE = 1e-3


def static(value: Any) -> dict[str, Any]:
    return {"a": 0, "k": value}


def static_transform(opacity: float = 100) -> dict[str, Any]:
    """A Lottie transform that moves nothing (anchor, position, scale, rotation at rest), ``opacity`` in %."""
    return {"a": static([0, 0]), "p": static([0, 0]), "s": static([100, 100]), "r": static(0), "o": static(opacity)}


def keyframed(values: list, wrap: bool = False) -> dict[str, Any]:
    """A property holding ``values[k]`` at frame ``k`` (linear easing); static when constant.

    ``wrap`` wraps scalars in a list (Lottie keyframe values are arrays); a last
    keyframe at ``t = N`` repeats frame 0 so the loop closes.
    """
    if all(v == values[0] for v in values[1:]):
        return static(values[0])
    box = (lambda v: [v]) if wrap else (lambda v: v)
    keys = [{"t": k, "s": box(v), "i": LINEAR_IN, "o": LINEAR_OUT} for k, v in enumerate(values)]
    keys.append({"t": len(values), "s": box(values[0])})
    return {"a": 1, "k": keys}


def num(attrs: dict[str, str], key: str, default: float) -> float:
    values = parse_numbers(attrs.get(key))
    return float(values[0]) if values and np.isfinite(values[0]) else default


def rounded(a: np.ndarray, precision: int) -> list:
    return (np.round(np.asarray(a, dtype=np.float64), precision) + 0.0).tolist()  # + 0.0: no -0.0


def gradient_of(shape: Any, which: str) -> Any:
    """The shape's gradient paint for ``"fill"`` / ``"stroke"`` (``None`` = flat colour)."""
    paint = getattr(shape, "paint", None)
    grad = getattr(paint, which, None) if paint is not None else None
    return grad if grad is not None and len(grad.gradient.stops) > 0 else None


def drawable_gradient(grad: Any, maps: np.ndarray) -> bool:
    """Whether a gradient paint has a Lottie form under the ``(N, 3, 3)`` maps.

    Not drawable (the shape keeps its flat mean colour): fewer than two stops, a
    zero-length linear axis or zero radius, or a map that collapses the plane: a frame
    whose ``|det L|`` is at most ``1e-9`` times its largest entry squared (``L`` the map's
    linear part; the bound itself counts as collapsed).
    """
    g = grad.gradient
    if len(g.stops) < 2 or not np.isfinite(maps).all():
        return False
    geo = g.geometry
    if g.kind == "linear":
        if math.hypot(geo["x2"] - geo["x1"], geo["y2"] - geo["y1"]) <= 0:
            return False
    elif not geo.get("r", 0.0) > 0:
        return False
    det = np.abs(np.linalg.det(maps[:, :2, :2]))
    scale = np.abs(maps[:, :2, :2]).max(axis=(1, 2)) ** 2
    return bool(np.all(det > 1e-9 * np.maximum(scale, 1e-300)))


def _stops(gradient: Any) -> dict[str, Any]:
    stops = gradient.stops
    flat: list[float] = []
    for s in stops:
        flat += [round(float(s.offset), 4), *(round(float(c), 4) for c in s.color)]
    if any(s.opacity < 1.0 for s in stops):
        for s in stops:
            flat += [round(float(s.offset), 4), round(float(s.opacity), 4)]
    return {"p": len(stops), "k": static(flat)}


@dataclass
class GradientFrames:
    """A gradient's Lottie geometry per frame (canvas, or a group's frame when ``group`` is set)."""

    kind: int  # 1 linear, 2 radial
    start: np.ndarray  # (N, 2)
    end: np.ndarray  # (N, 2)
    highlight: np.ndarray | None = None  # (N,) %, radial
    angle: np.ndarray | None = None  # (N,) degrees, radial
    group: np.ndarray | None = None  # (N, 2, 3) group transform G (radial, anisotropic)


def gradient_frames(grad: Any, maps: np.ndarray, allow_group: bool = True) -> GradientFrames:
    """Per-frame Lottie geometry of a gradient paint under the ``(N, 3, 3)`` maps ``M_k``.

    A radial gradient's highlight is the focus's distance from the centre in % of the radius
    (a radius under ``1e-12`` counts as ``1e-12``), clipped to ``[0, 99]``: a centred focus is 0,
    a focus on or outside the circle is drawn just inside it, at 99.
    """
    g = grad.gradient.geometry
    lin, b = maps[:, :2, :2], maps[:, :2, 2]
    if grad.gradient.kind == "linear":
        p1, p2 = np.array([g["x1"], g["y1"]]), np.array([g["x2"], g["y2"]])
        d = p2 - p1
        start = np.einsum("nij,j->ni", lin, p1) + b
        dd = float(d @ d)
        if dd <= 0:  # a degenerate axis paints the last stop: any tiny axis past it will do
            return GradientFrames(1, start, start + 1e-3)
        w = np.einsum("nji,j->ni", np.linalg.inv(lin), d) / dd  # L⁻ᵀ d / |d|²
        return GradientFrames(1, start, start + w / np.sum(w * w, axis=-1, keepdims=True))
    c, f, r = np.array([g["cx"], g["cy"]]), np.array([g["fx"], g["fy"]]), float(g["r"])
    u, sig, vt = np.linalg.svd(lin)
    flip = np.linalg.det(u) < 0
    u[flip, :, 1] *= -1
    sig[flip, 1] *= -1
    ratio = sig[:, 1] / sig[:, 0]
    if allow_group and np.any(np.abs(np.abs(ratio) - 1.0) > ISOTROPY_TOLERANCE):  # (σ2 < 0: u made a rotation)
        centre = sig[:, :1] * np.einsum("nij,j->ni", vt, c)
        focal = sig[:, :1] * np.einsum("nij,j->ni", vt, f)
        radius = sig[:, 0] * r
        group = np.concatenate([u * np.stack([np.ones_like(ratio), ratio], -1)[:, None, :], b[..., None]], -1)
    else:
        scale = np.sqrt(np.abs(np.linalg.det(lin)))
        centre = np.einsum("nij,j->ni", lin, c) + b
        focal = np.einsum("nij,j->ni", lin, f) + b
        radius, group = scale * r, None
    off = focal - centre
    dist = np.linalg.norm(off, axis=-1)
    highlight = np.clip(100.0 * dist / np.maximum(radius, 1e-12), 0.0, 99.0)
    angle = np.degrees(np.arctan2(off[:, 1], off[:, 0]))
    end = centre + np.stack([radius, np.zeros_like(radius)], -1)  # e − s along +x: angle is absolute
    return GradientFrames(2, centre, end, highlight, angle, group)


def _gradient_props(frames: GradientFrames, precision: int) -> dict[str, Any]:
    out: dict[str, Any] = {"t": frames.kind, "s": keyframed(rounded(frames.start, precision)),
                           "e": keyframed(rounded(frames.end, precision))}
    if frames.kind == 2 and frames.highlight is not None and frames.angle is not None:  # (radial: both set)
        out["h"] = keyframed(rounded(frames.highlight, 3), wrap=True)
        out["a"] = keyframed(rounded(np.unwrap(np.radians(frames.angle)) * 180 / math.pi, 3), wrap=True)
    return out


def fill_item(shape: Any, frames: GradientFrames | None, precision: int) -> dict[str, Any] | None:
    """The ``fl`` / ``gf`` item of a shape (``frames``: its gradient geometry), ``None`` without fill."""
    a = shape.attributes
    rule = 2 if a.get("fill-rule", "nonzero").strip() == "evenodd" else 1
    grad = gradient_of(shape, "fill")
    if grad is not None and frames is not None:
        return {"ty": "gf", "nm": "fill", "o": static(round(100.0 * grad.opacity, 3)), "r": rule,
                "g": _stops(grad.gradient), **_gradient_props(frames, precision)}
    fill = parse_color(a.get("fill", "black"))
    if fill is None:
        return None
    return {"ty": "fl", "nm": "fill", "c": static([round(c, 4) for c in fill[:3]]),
            "o": static(round(100.0 * fill[3] * num(a, "fill-opacity", 1.0), 3)), "r": rule}


def stroke_item(shape: Any, maps: np.ndarray | None, precision: int) -> dict[str, Any] | None:
    """The ``st`` / ``gs`` item of a shape (``maps``: ``(N, 3, 3)`` moves of its stroke gradient).

    ``stroke-dasharray`` drops negative lengths and keeps zero ones (a zero dash with round caps
    draws dots); an odd list is repeated, and a pattern of total length 0 draws a solid stroke.
    """
    a = shape.attributes
    width = num(a, "stroke-width", 1.0)
    grad = gradient_of(shape, "stroke")
    stroke = parse_color(a.get("stroke", "none"))
    if width <= 0 or (stroke is None and grad is None):
        return None
    common: dict[str, Any] = {
        "w": static(round(width, 4)),
        "lc": _LINECAP.get(a.get("stroke-linecap", "butt").strip(), 1),
        "lj": _LINEJOIN.get(a.get("stroke-linejoin", "miter").strip(), 1),
        "ml": round(num(a, "stroke-miterlimit", 4.0), 4),
    }
    dashes = [d for d in parse_numbers(a.get("stroke-dasharray")) if d >= 0]
    if dashes and sum(dashes) > 0:
        if len(dashes) % 2:
            dashes = dashes * 2
        common["d"] = [{"n": "dg"[j % 2], "nm": "dg"[j % 2], "v": static(round(d, 4))} for j, d in enumerate(dashes)]
        common["d"].append({"n": "o", "nm": "o", "v": static(round(num(a, "stroke-dashoffset", 0.0), 4))})
    if grad is not None and maps is not None:
        props = _gradient_props(gradient_frames(grad, maps, allow_group=False), precision)
        return {"ty": "gs", "nm": "stroke", "o": static(round(100.0 * grad.opacity, 3)),
                "g": _stops(grad.gradient), **props, **common}
    if stroke is None:
        return None
    return {"ty": "st", "nm": "stroke", "c": static([round(c, 4) for c in stroke[:3]]),
            "o": static(round(100.0 * stroke[3] * num(a, "stroke-opacity", 1.0), 3)), **common}


def group_transform(group: np.ndarray, precision: int) -> dict[str, Any]:
    """Lottie ``tr`` of per-frame maps ``[U diag(1, ρ) | b]`` (``U`` a rotation)."""
    theta = np.arctan2(group[:, 1, 0], group[:, 0, 0])
    rot = np.degrees(np.unwrap(theta))
    ratio = np.cos(theta) * group[:, 1, 1] - np.sin(theta) * group[:, 0, 1]  # signed: a reflection flips it
    return {"ty": "tr", "nm": "gradient frame", "a": static([0, 0]),
            "p": keyframed(rounded(group[:, :, 2], precision)),
            "r": keyframed(rounded(rot, 4), wrap=True),
            "s": keyframed(rounded(np.stack([np.full_like(ratio, 100.0), 100.0 * ratio], -1), 4)),
            "o": static(100)}


def is_drawn(shape: Any) -> bool:
    """Whether the shape paints anything (visible, with a fill or a stroke)."""
    a = shape.attributes
    if a.get("display", "").strip() == "none" or a.get("visibility", "").strip() in ("hidden", "collapse"):
        return False
    fill = parse_color(a.get("fill", "black")) is not None or gradient_of(shape, "fill") is not None
    stroke = parse_color(a.get("stroke", "none")) is not None or gradient_of(shape, "stroke") is not None
    return (fill or (stroke and num(a, "stroke-width", 1.0) > 0)) and num(a, "opacity", 1.0) > 0
