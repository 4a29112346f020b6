"""Lottie export: ``animation.json``, one shape layer per SVG shape, paths keyframed per frame.

The document follows the Lottie specification 1.0 (lottie.github.io/lottie-spec):

* ``fr`` = fps, ``ip`` = 0, ``op`` = number of frames; players loop ``[ip, op)``.
* Layers are listed top first (Lottie's order), i.e. the shapes' paint order
  reversed; each layer is one visible shape with its element opacity as the
  layer opacity, its subpaths (:mod:`flexiclip.export.lottie_paths`), then its
  stroke and fill (stroke above fill unless ``paint-order`` says otherwise).
* Paths are keyframed at every frame ``k`` (time ``t = k``) with linear easing,
  plus one keyframe at ``t = N`` repeating frame 0 so the loop closes; at integer
  times a player shows exactly the exported frames. Shapes that do not move are
  written static.
* Coordinates are rounded to ``precision`` decimals (default 2: at most 0.005 px
  off, see the README for the measured cost).
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flexiclip.clipart.clipart import SvgShape
from flexiclip.clipart.svg_style import parse_color, parse_numbers
from flexiclip.export.lottie_paths import BezierTopology, bezier_topology
from flexiclip.export.svg_frames import _check_binding, _check_vertices
from flexiclip.io_utils import atomic_write_text
from flexiclip.mesh.mesh import Mesh

#: Decimal places of coordinates in ``animation.json``.
LOTTIE_PRECISION = 2
_LINECAP = {"butt": 1, "round": 2, "square": 3}
_LINEJOIN = {"miter": 1, "miter-clip": 1, "arcs": 1, "round": 2, "bevel": 3}
_LINEAR_IN = {"x": [1], "y": [1]}
_LINEAR_OUT = {"x": [0], "y": [0]}
_INTEGRAL_FLOAT = re.compile(r"(?<=[\[,:])(-?\d+)\.0(?=[,\]}])")


def _static(value: Any) -> dict[str, Any]:
    return {"a": 0, "k": value}


def _num(attrs: dict[str, str], key: str, default: float) -> float:
    values = parse_numbers(attrs.get(key))
    return float(values[0]) if values and np.isfinite(values[0]) else default


def _rounded(a: np.ndarray, precision: int) -> list:
    return (np.round(a, precision) + 0.0).tolist()  # + 0.0 turns -0.0 into 0.0


def is_drawn(shape: SvgShape) -> bool:
    """Whether the shape paints anything (visible, with a fill or a stroke)."""
    a = shape.attributes
    if a.get("display", "").strip() == "none" or a.get("visibility", "").strip() in ("hidden", "collapse"):
        return False
    fill = parse_color(a.get("fill", "black"))
    stroke = parse_color(a.get("stroke", "none"))
    has_stroke = stroke is not None and _num(a, "stroke-width", 1.0) > 0
    return (fill is not None or has_stroke) and _num(a, "opacity", 1.0) > 0


def paint_items(shape: SvgShape) -> list[dict[str, Any]]:
    """The shape's Lottie fill (``fl``) and stroke (``st``) items, in Lottie order (top first)."""
    a = shape.attributes
    items: list[dict[str, Any]] = []
    fill = parse_color(a.get("fill", "black"))
    if fill is not None:
        items.append({
            "ty": "fl", "nm": "fill",
            "c": _static([round(c, 4) for c in fill[:3]]),
            "o": _static(round(100.0 * fill[3] * _num(a, "fill-opacity", 1.0), 3)),
            "r": 2 if a.get("fill-rule", "nonzero").strip() == "evenodd" else 1,
        })
    stroke = parse_color(a.get("stroke", "none"))
    width = _num(a, "stroke-width", 1.0)
    if stroke is not None and width > 0:
        st: dict[str, Any] = {
            "ty": "st", "nm": "stroke",
            "c": _static([round(c, 4) for c in stroke[:3]]),
            "o": _static(round(100.0 * stroke[3] * _num(a, "stroke-opacity", 1.0), 3)),
            "w": _static(round(width, 4)),
            "lc": _LINECAP.get(a.get("stroke-linecap", "butt").strip(), 1),
            "lj": _LINEJOIN.get(a.get("stroke-linejoin", "miter").strip(), 1),
            "ml": round(_num(a, "stroke-miterlimit", 4.0), 4),
        }
        dashes = [d for d in parse_numbers(a.get("stroke-dasharray")) if d >= 0]
        if dashes and sum(dashes) > 0:
            if len(dashes) % 2:
                dashes = dashes * 2
            st["d"] = [{"n": "dg"[j % 2], "nm": "dg"[j % 2], "v": _static(round(d, 4))} for j, d in enumerate(dashes)]
            st["d"].append({"n": "o", "nm": "o", "v": _static(round(_num(a, "stroke-dashoffset", 0.0), 4))})
        stroke_below = a.get("paint-order", "normal").strip().split()[:1] == ["stroke"]
        items = items + [st] if stroke_below else [st] + items
    return items


def _bezier(sub: BezierTopology, points: np.ndarray, precision: int) -> list[dict[str, Any]]:
    """``(N, P, 2)`` points → ``N`` Lottie Bezier values of one subpath."""
    v, tin, tout = sub.evaluate(points)
    v, tin, tout = (_rounded(x, precision) for x in (v, tin, tout))
    return [{"c": sub.closed, "v": v[k], "i": tin[k], "o": tout[k]} for k in range(len(v))]


def path_item(sub: BezierTopology, points: np.ndarray, precision: int, name: str) -> dict[str, Any]:
    """A Lottie path (``sh``) keyframed over frames; static when it never moves.

    ``points`` is ``(N, P, 2)``, the shape's points per frame.
    """
    values = _bezier(sub, points, precision)
    if all(b == values[0] for b in values[1:]):
        return {"ty": "sh", "nm": name, "ks": _static(values[0])}
    keys = [{"t": k, "s": [b], "i": _LINEAR_IN, "o": _LINEAR_OUT} for k, b in enumerate(values)]
    keys.append({"t": len(values), "s": [values[0]]})  # the loop closes on frame 0
    return {"ty": "sh", "nm": name, "ks": {"a": 1, "k": keys}}


def _layer_transform(opacity: float) -> dict[str, Any]:
    return {"a": _static([0, 0]), "p": _static([0, 0]), "s": _static([100, 100]), "r": _static(0),
            "o": _static(round(100.0 * opacity, 3))}


def lottie_animation(
    shapes: Sequence[SvgShape],
    mesh: Mesh,
    vertices: np.ndarray,
    size: int,
    fps: float,
    name: str = "flexiclip",
    precision: int = LOTTIE_PRECISION,
) -> dict[str, Any]:
    """The Lottie document of a run as a JSON-ready dict.

    Parameters
    ----------
    shapes : sequence of SvgShape
        The clipart's shapes, in binding (= paint) order.
    mesh : Mesh
        Rest mesh with its point binding.
    vertices : np.ndarray
        ``(N, V, 2)`` deformed vertices per frame (canvas pixels).
    size : int
        Canvas side in pixels (``w = h = size``).
    fps : float
        Frames per second (``fr``).
    name : str
        Composition name (``nm``).
    precision : int
        Decimal places of path coordinates.

    Returns
    -------
    dict
        ``{"v", "ver", "fr", "ip": 0, "op": N, "w", "h", "nm", "assets", "layers"}``.
    """
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    v = _check_vertices(vertices, mesh, frames=True)
    offsets = _check_binding(shapes, mesh)
    n = v.shape[0]
    points = mesh.bound_points(v)  # (N, P, 2)
    layers: list[dict[str, Any]] = []
    for k, shape in enumerate(shapes):
        if not is_drawn(shape):
            continue
        rest_k = np.asarray(shape.points, dtype=np.float64)
        if rest_k.shape[0] == 0:
            continue
        subs = bezier_topology(shape.commands, rest_k)
        if not subs:
            continue
        pts = points[:, offsets[k] : offsets[k + 1]]
        items = [path_item(s, pts, precision, f"path {j}") for j, s in enumerate(subs)]
        layers.append({
            "ty": 4, "nm": f"shape {k}", "ip": 0, "op": n, "st": 0, "sr": 1, "ddd": 0,
            "ks": _layer_transform(_num(shape.attributes, "opacity", 1.0)),
            "shapes": items + paint_items(shape),
        })
    layers.reverse()  # Lottie lists the top layer first
    for i, layer in enumerate(layers):
        layer["ind"] = i + 1
    return {"v": "5.7.0", "ver": 10000, "nm": name, "fr": float(fps), "ip": 0, "op": n,
            "w": int(size), "h": int(size), "ddd": 0, "assets": [], "layers": layers}


def lottie_json(doc: dict[str, Any]) -> str:
    """Compact JSON text of a Lottie document (no spaces, ``12.0`` written as ``12``)."""
    return _INTEGRAL_FLOAT.sub(r"\1", json.dumps(doc, separators=(",", ":"), allow_nan=False))


def write_lottie(
    shapes: Sequence[SvgShape],
    mesh: Mesh,
    vertices: np.ndarray,
    size: int,
    fps: float,
    path: Path,
    name: str = "flexiclip",
    precision: int = LOTTIE_PRECISION,
) -> Path:
    """Write ``animation.json`` (compact JSON) atomically; arguments as :func:`lottie_animation`.

    Returns
    -------
    Path
        ``path``.
    """
    doc = lottie_animation(shapes, mesh, vertices, size, fps, name=name, precision=precision)
    return atomic_write_text(Path(path), lottie_json(doc))
