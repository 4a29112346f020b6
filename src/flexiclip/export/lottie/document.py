"""Lottie export: ``animation.json``, one shape layer per SVG shape, paths keyframed per frame.

The document follows the Lottie specification 1.0 (lottie.github.io/lottie-spec):

* ``fr`` = fps, ``ip`` = 0, ``op`` = number of frames; players loop ``[ip, op)``.
* Layers are listed top first (Lottie's order), i.e. the shapes' paint order
  reversed; each layer is one visible shape with its element opacity as the
  layer opacity, its subpaths (:mod:`flexiclip.export.lottie.paths`), then its
  stroke and fill (stroke above fill unless ``paint-order`` says otherwise).
* Paths are keyframed at every frame ``k`` (time ``t = k``) with linear easing,
  plus one keyframe at ``t = N`` repeating frame 0 so the loop closes; at integer
  times a player shows exactly the exported frames. Shapes that do not move are
  written static.
* Coordinates are rounded to ``precision`` decimals (default 2: at most 0.005 px
  off; benchmarks/README.md, lottie_export.py, has the measured cost).
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flexiclip.export.lottie.clip import ClipIndex
from flexiclip.export.lottie.paint import (
    drawable_gradient,
    fill_item,
    gradient_frames,
    gradient_of,
    group_transform,
    is_drawn,
    num,
    static_transform,
    stroke_item,
)
from flexiclip.export.lottie.paths import BezierTopology, bezier_topology, path_item
from flexiclip.export.shape_affine_fit import homogeneous, shape_affine_fit
from flexiclip.export.shape_points import bound_frame_points, per_shape
from flexiclip.io_utils import atomic_write_text
from flexiclip.mesh.mesh import Mesh
from flexiclip.svg.shape import SvgShape
from flexiclip.svg.source import SvgSource

#: Decimal places of coordinates in ``animation.json``.
LOTTIE_PRECISION = 2
#: A JSON string (left as it is: a name may hold ``:1.0,``), or an integral float's ``.0`` to drop.
_INTEGRAL_FLOAT = re.compile(r'"(?:[^"\\]|\\.)*"|(?<=[\[,:])(-?\d+)\.0(?=[,\]}])')


def _moves(shape: SvgShape, pts: np.ndarray, which: str) -> np.ndarray | None:
    """``(N, 3, 3)`` per-frame maps gradient → canvas of the shape's ``which`` gradient, if any."""
    grad = gradient_of(shape, which)
    if grad is None:
        return None
    a = homogeneous(shape_affine_fit(np.asarray(shape.points, dtype=np.float64), pts))  # (N, 3, 3)
    maps = a @ np.asarray(grad.to_canvas, dtype=np.float64)
    return maps if drawable_gradient(grad, maps) else None  # else the flat mean colour is drawn


def shape_items(shape: SvgShape, subs: list[BezierTopology], pts: np.ndarray, precision: int) -> list[dict[str, Any]]:
    """The Lottie items of one shape (paths, stroke, fill; top first) over ``(N, P, 2)`` points."""
    fill_maps = _moves(shape, pts, "fill")
    frames = gradient_frames(gradient_of(shape, "fill"), fill_maps) if fill_maps is not None else None
    fill = fill_item(shape, frames, precision)
    stroke = stroke_item(shape, _moves(shape, pts, "stroke"), precision)
    stroke_below = shape.attributes.get("paint-order", "normal").strip().split()[:1] == ["stroke"]
    paths = [path_item(s, pts, precision, f"path {j}") for j, s in enumerate(subs)]
    if frames is None or frames.group is None or fill is None:
        styles = [x for x in ([fill, stroke] if stroke_below else [stroke, fill]) if x is not None]
        return paths + styles
    # An elliptical radial gradient: the fill lives in the gradient's frame G (keyframed
    # transform), its paths mapped there by G⁻¹; the stroke stays on the canvas.
    g = frames.group
    inv = np.linalg.inv(g[:, :, :2])
    local = np.einsum("nij,npj->npi", inv, pts - g[:, None, :, 2])
    fill_group = {"ty": "gr", "nm": "gradient fill", "np": len(subs) + 1,
                  "it": [path_item(s, local, precision, f"path {j}") for j, s in enumerate(subs)]
                  + [fill, group_transform(g, precision)]}
    if stroke is None:
        return [fill_group]
    stroke_group = {"ty": "gr", "nm": "stroke", "np": len(subs) + 1,
                    "it": paths + [stroke, {"ty": "tr", **static_transform()}]}
    return [fill_group, stroke_group] if stroke_below else [stroke_group, fill_group]


def lottie_animation(
    shapes: Sequence[SvgShape],
    mesh: Mesh,
    vertices: np.ndarray,
    size: int,
    fps: float,
    name: str = "flexiclip",
    precision: int = LOTTIE_PRECISION,
    source: SvgSource | None = None,
) -> dict[str, Any]:
    """The Lottie document of a run as a JSON-ready dict.

    Parameters
    ----------
    shapes, mesh, vertices
        As in :func:`~flexiclip.export.shape_points.bound_frame_points` (binding
        order is paint order).
    size : int
        Canvas side in pixels (``w = h = size``).
    fps : float
        Frames per second (``fr``).
    name : str
        Composition name (``nm``).
    precision : int
        Decimal places of path coordinates.
    source : SvgSource, optional
        The clipart's source document (``Clipart.source``): its clip paths become
        layer masks (:mod:`flexiclip.export.lottie.clip`).

    Returns
    -------
    dict
        ``{"v", "ver", "fr", "ip": 0, "op": N, "w", "h", "nm", "assets", "layers"}``.
    """
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    v, offsets, points = bound_frame_points(shapes, mesh, vertices)  # points: (N, P, 2)
    n = v.shape[0]
    layers: list[dict[str, Any]] = []
    clips = ClipIndex(source) if source is not None and len(source.elements) == len(shapes) else None
    shape_points = per_shape(points, offsets)
    for k, (shape, pts) in enumerate(zip(shapes, shape_points)):
        if not is_drawn(shape):
            continue
        rest_k = np.asarray(shape.points, dtype=np.float64)
        if rest_k.shape[0] == 0:
            continue
        subs = bezier_topology(shape.commands, rest_k)
        if not subs:
            continue
        layers.append({
            "ty": 4, "nm": f"shape {k}", "ip": 0, "op": n, "st": 0, "sr": 1, "ddd": 0,
            "ks": static_transform(round(100.0 * num(shape.attributes, "opacity", 1.0), 3)),
            "shapes": shape_items(shape, subs, pts, precision),
        })
        masks = clips.masks(k, list(shapes), shape_points, precision) if clips is not None else []
        if masks:
            layers[-1].update({"hasMask": True, "masksProperties": masks})
        matte = clips.matte(k, list(shapes), shape_points, precision) if clips is not None else []
        if matte:  # a luma track matte: the layer listed just above (in Lottie order) the masked one
            layers[-1]["tt"] = 3
            layers.append({"ty": 4, "nm": f"mask of shape {k}", "ip": 0, "op": n, "st": 0, "sr": 1, "ddd": 0,
                           "td": 1, "ks": static_transform(100.0), "shapes": matte})
    layers.reverse()  # Lottie lists the top layer first
    for i, layer in enumerate(layers):
        layer["ind"] = i + 1
    return {"v": "5.7.0", "ver": 10000, "nm": name, "fr": float(fps), "ip": 0, "op": n,
            "w": int(size), "h": int(size), "ddd": 0, "assets": [], "layers": layers}


def lottie_json(doc: dict[str, Any]) -> str:
    """Compact JSON text of a Lottie document (no spaces, the number ``12.0`` written as ``12``;
    strings are kept as they are)."""
    text = json.dumps(doc, separators=(",", ":"), allow_nan=False)
    return _INTEGRAL_FLOAT.sub(lambda m: m[0] if m[1] is None else m[1], text)


def write_lottie(shapes: Sequence[SvgShape], mesh: Mesh, vertices: np.ndarray, size: int, fps: float, path: Path,
                 name: str = "flexiclip", precision: int = LOTTIE_PRECISION, source: SvgSource | None = None) -> Path:
    """Write ``animation.json`` (compact JSON) atomically; arguments as :func:`lottie_animation`.

    Returns
    -------
    Path
        ``path``.
    """
    doc = lottie_animation(shapes, mesh, vertices, size, fps, name=name, precision=precision, source=source)
    return atomic_write_text(Path(path), lottie_json(doc))
