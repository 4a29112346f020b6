"""One SVG file that plays the animation in a browser (SMIL ``<animate>`` on ``d``).

Each path keeps its paint attributes and gets a child
``<animate attributeName="d" values="d_0;d_1;…" dur="N/fps s" repeatCount="indefinite">``.
Every frame's ``d`` has the same command structure (the shape's commands with
moved points), so browsers can also interpolate between frames.

With the clipart's source document (``source=``) the file is that document
(:mod:`flexiclip.export.svg_paint`): gradients, clip paths, masks, filters and
opacity kept; moved paint servers play ``<animateTransform>`` beside the paths.

Timing: with ``calcMode="discrete"`` (default) the ``N`` values split the
duration evenly, so frame ``k`` shows during ``[k / fps, (k + 1) / fps)``. With
``"linear"`` the first frame is appended once more, giving ``N`` intervals of
``1 / fps`` and a seamless loop.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from flexiclip.clipart.clipart import SvgShape
from flexiclip.clipart.svg_source import SvgSource, to_string
from flexiclip.clipart.svg_write import SVG_NS, path_data, shape_element
from flexiclip.export.svg_frames import bound_frame_points
from flexiclip.io_utils import atomic_write_text
from flexiclip.mesh.mesh import Mesh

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
        from flexiclip.export.paint_animation import animate_plan
        from flexiclip.export.svg_paint import frame_root, plan_paint

        plan = plan_paint(source, shapes, [points[:, offsets[k]:offsets[k + 1]] for k in range(len(shapes))],
                          precision, (mesh.vertices, v))
        root, twins = frame_root(source, plan, 0, all_frames=True)
        animate_plan(root, twins, source, plan, dur, calc_mode)
        return to_string(source.canvas_document(size, root))
    body: list[str] = []
    for k, shape in enumerate(shapes):
        pts = points[:, offsets[k] : offsets[k + 1]]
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
    shapes : sequence of SvgShape
        The clipart's shapes, in binding order.
    mesh : Mesh
        Rest mesh with its point binding.
    vertices : np.ndarray
        ``(N, V, 2)`` deformed vertices per frame.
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
