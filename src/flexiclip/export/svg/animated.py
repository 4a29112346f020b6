"""One SVG file that plays the animation in a browser (SMIL ``<animate>`` on ``d``).

Each path keeps its paint attributes and gets a child
``<animate attributeName="d" values="d_0;d_1;…" dur="N/fps s" repeatCount="indefinite">``.
Every frame's ``d`` has the same command structure (the shape's commands with
moved points), so browsers can also interpolate between frames.

With the clipart's source document (``source=``) the file is that document
(:mod:`flexiclip.export.svg.paint`): gradients, clip paths, masks, filters and
opacity kept; moved paint servers play ``<animateTransform>`` beside the paths
(:func:`animate_plan`: each moved map decomposed as
``translate · rotate · skewX · scale``, :func:`decompose_affine`).

Timing: with ``calcMode="discrete"`` (default) the ``N`` values split the
duration evenly, so frame ``k`` shows during ``[k / fps, (k + 1) / fps)``. With
``"linear"`` the first frame is appended once more, giving ``N`` intervals of
``1 / fps`` and a seamless loop.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from flexiclip.export.shape_points import bound_frame_points, per_shape
from flexiclip.export.svg.paint import PaintPlan, frame_root, plan_paint
from flexiclip.io_utils import atomic_write_text
from flexiclip.mesh.mesh import Mesh
from flexiclip.svg.names import SVG_NS, local_tag
from flexiclip.svg.shape import SvgShape
from flexiclip.svg.source import SvgSource, to_string
from flexiclip.svg.write import path_data, shape_element

CALC_MODES = ("discrete", "linear")


def animated_svg_string(
    shapes: Sequence[SvgShape],
    mesh: Mesh,
    vertices: np.ndarray,
    size: int,
    fps: float,
    calc_mode: str = "discrete",
    precision: int = 3,
    source: SvgSource | None = None,
) -> str:
    """The animated SVG document; arguments as :func:`write_animated_svg`."""
    if calc_mode not in CALC_MODES:
        raise ValueError(f"calc_mode must be one of {CALC_MODES}, got {calc_mode!r}")
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    v, offsets, points = bound_frame_points(shapes, mesh, vertices)  # points: (N, P, 2)
    n = v.shape[0]
    dur = f"{n / fps:.6g}s"
    if source is not None:
        plan = plan_paint(source, shapes, per_shape(points, offsets), precision, (mesh.vertices, v))
        root, twins = frame_root(source, plan, 0, all_frames=True)
        animate_plan(root, twins, source, plan, dur, calc_mode)
        return to_string(source.canvas_document(size, root))
    body: list[str] = []
    for shape, pts in zip(shapes, per_shape(points, offsets)):
        ds = [path_data(shape.commands, pts[i], precision) for i in range(n)]
        if all(d == ds[0] for d in ds):
            body.append(shape_element(shape, pts[0], precision=precision))
            continue
        values = ds + [ds[0]] if calc_mode == "linear" else ds
        anim = (
            f'<animate attributeName="d" values={quoteattr(";".join(values))} dur="{dur}" begin="0s" '
            f'repeatCount="indefinite" calcMode="{calc_mode}"/>'
        )
        body.append(shape_element(shape, pts[0], inner=anim, precision=precision))
    return (
        f'<svg xmlns="{SVG_NS}" viewBox="0 0 {size} {size}" width="{size}" height="{size}">'
        + "".join(body)
        + "</svg>"
    )


def write_animated_svg(
    shapes: Sequence[SvgShape],
    mesh: Mesh,
    vertices: np.ndarray,
    size: int,
    fps: float,
    path: Path,
    calc_mode: str = "discrete",
    precision: int = 3,
    source: SvgSource | None = None,
) -> Path:
    """Write the looping animated SVG to ``path``.

    Parameters
    ----------
    shapes, mesh, vertices
        As in :func:`~flexiclip.export.shape_points.bound_frame_points`.
    size : int
        Canvas side in pixels.
    fps : float
        Frames per second; one loop lasts ``N / fps`` seconds.
    path : Path
        Output file (its folder is created if missing).
    calc_mode : str
        ``"discrete"`` (frames exactly as rendered) or ``"linear"`` (browser
        interpolates between frames).
    precision : int
        Decimal places of coordinates.
    source : SvgSource, optional
        The clipart's source document: the file keeps its paint, and moved
        gradients / clip paths / masks play ``<animateTransform>`` with their parts.

    Returns
    -------
    Path
        ``path``.
    """
    text = animated_svg_string(shapes, mesh, vertices, size, fps, calc_mode, precision, source)
    return atomic_write_text(Path(path), text)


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
