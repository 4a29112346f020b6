"""Vector frames: the clipart's own paths, carried by the deformed mesh.

Each shape's points move with the mesh (:mod:`flexiclip.export.shape_points`);
re-emitting each shape's commands with its moved points gives a frame that keeps
all of the shape's paint attributes.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from flexiclip.export.shape_points import (
    bound_frame_points,
    deformed_shape_points,
    per_shape,
)
from flexiclip.export.svg.paint import frame_root, plan_paint
from flexiclip.io_utils import atomic_write_text
from flexiclip.mesh.mesh import Mesh
from flexiclip.svg.shape import SvgShape
from flexiclip.svg.source import SvgSource, to_string
from flexiclip.svg.write import shapes_to_svg_string

#: Decimal places written for coordinates: rounding error ≤ 5e-6 px.
FRAME_PRECISION = 5


def frame_svg_string(shapes: Sequence[SvgShape], mesh: Mesh, vertices: np.ndarray, size: int,
                     precision: int = FRAME_PRECISION, source: SvgSource | None = None) -> str:
    """One frame as a standalone SVG document (``size × size`` canvas).

    ``vertices`` is ``(V, 2)``; see :func:`~flexiclip.export.shape_points.deformed_shape_points`.
    With the clipart's ``source`` document the frame keeps all of its paint (gradients
    moved with their parts, clip paths, masks, filters, opacity:
    :mod:`flexiclip.export.svg.paint`); without it, flat paths.
    """
    points = deformed_shape_points(shapes, mesh, vertices)  # checks vertices and the binding
    if source is None:
        return shapes_to_svg_string(shapes, size, points=points, precision=precision)
    v = np.asarray(vertices, dtype=np.float64)
    plan = plan_paint(source, shapes, [p[None] for p in points], precision, (mesh.vertices, v[None]))
    return to_string(source.canvas_document(size, frame_root(source, plan, 0)[0]))


def write_svg_frames(
    shapes: Sequence[SvgShape],
    mesh: Mesh,
    vertices: np.ndarray,
    size: int,
    folder: Path,
    precision: int = FRAME_PRECISION,
    source: SvgSource | None = None,
) -> list[Path]:
    """Write ``frame_000.svg``, ``frame_001.svg``, … into ``folder``.

    Parameters
    ----------
    shapes, mesh, vertices
        As in :func:`~flexiclip.export.shape_points.bound_frame_points` (the
        shapes' paint attributes are kept).
    size : int
        Canvas side in pixels.
    folder : Path
        Output folder (created if missing); nothing is written elsewhere.
    precision : int
        Decimal places of coordinates (default 5).
    source : SvgSource, optional
        The clipart's source document: frames keep its paint (see :func:`frame_svg_string`).

    Returns
    -------
    list of Path
        The ``N`` files written, in frame order.
    """
    texts = frame_svg_strings(shapes, mesh, vertices, size, precision, source)
    return write_frame_texts(texts, folder)


def frame_svg_strings(shapes: Sequence[SvgShape], mesh: Mesh, vertices: np.ndarray, size: int,
                      precision: int = FRAME_PRECISION, source: SvgSource | None = None) -> list[str]:
    """Every frame's standalone SVG document, ``(N, V, 2)`` ``vertices``; as :func:`write_svg_frames`."""
    v, offsets, pts = bound_frame_points(shapes, mesh, vertices)
    if source is None:
        return [frame_svg_string(shapes, mesh, frame, size, precision) for frame in v]
    plan = plan_paint(source, shapes, per_shape(pts, offsets), precision, (mesh.vertices, v))
    return [to_string(source.canvas_document(size, frame_root(source, plan, i)[0])) for i in range(len(v))]


def write_frame_texts(texts: Sequence[str], folder: Path) -> list[Path]:
    """Write frame documents ``texts`` as ``frame_000.svg``, … into ``folder`` (created if missing)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    digits = max(3, len(str(len(texts) - 1)))
    paths = []
    for i, text in enumerate(texts):
        path = folder / f"frame_{i:0{digits}d}.svg"
        atomic_write_text(path, text)
        paths.append(path)
    return paths
