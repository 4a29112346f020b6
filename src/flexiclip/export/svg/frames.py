"""Vector frames: the clipart's own paths, carried by the deformed mesh.

Every SVG anchor and control point is bound to a rest face with barycentric
coordinates (``Mesh.point_face`` / ``Mesh.point_bary``); moving the mesh moves
the points, and re-emitting each shape's commands with its moved points gives
a frame that keeps all of the shape's paint attributes.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from flexiclip.clipart.clipart import SvgShape
from flexiclip.clipart.svg_source import SvgSource, to_string
from flexiclip.clipart.svg_write import shapes_to_svg_string
from flexiclip.errors import MeshError
from flexiclip.io_utils import atomic_write_text
from flexiclip.mesh.mesh import Mesh

#: Decimal places written for coordinates: rounding error ≤ 5e-6 px.
FRAME_PRECISION = 5


def _check_binding(shapes: Sequence[SvgShape], mesh: Mesh) -> np.ndarray:
    """``(K + 1,)`` offsets of each shape's points in the mesh binding."""
    counts = [int(np.asarray(s.points).shape[0]) for s in shapes]
    offsets = np.concatenate([[0], np.cumsum(counts, dtype=np.int64)])
    bound = int(np.asarray(mesh.point_face).shape[0])
    if int(offsets[-1]) != bound:
        raise MeshError(
            f"the mesh binds {bound} SVG points but the shapes have {int(offsets[-1])}; "
            "rebuild the mesh for this clipart (delete the run's mesh.npz)"
        )
    return offsets


def _check_vertices(vertices: np.ndarray, mesh: Mesh, frames: bool) -> np.ndarray:
    v = np.asarray(vertices, dtype=np.float64)
    want = (mesh.num_vertices, 2)
    if (frames and (v.ndim != 3 or v.shape[1:] != want)) or (not frames and v.shape != want):
        shape = f"(N, {want[0]}, 2)" if frames else f"({want[0]}, 2)"
        raise ValueError(f"vertices must be {shape} for this mesh, got {v.shape}")
    if not np.isfinite(v).all():
        raise ValueError("vertices contain NaN or infinite values")
    return v


def bound_frame_points(shapes: Sequence[SvgShape], mesh: Mesh,
                       vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Checked frames and every SVG point carried by them (shared by the animated exports).

    Parameters
    ----------
    shapes : sequence of SvgShape
        The clipart's shapes, in the order the mesh binding was built from.
    mesh : Mesh
        Rest mesh with its point binding.
    vertices : np.ndarray
        ``(N, V, 2)`` deformed vertices per frame.

    Returns
    -------
    tuple of np.ndarray
        ``(N, V, 2)`` float64 vertices, ``(K + 1,)`` offsets of each shape's points and
        ``(N, P, 2)`` bound points of all shapes.
    """
    v = _check_vertices(vertices, mesh, frames=True)
    offsets = _check_binding(shapes, mesh)
    return v, offsets, mesh.bound_points(v)


def deformed_shape_points(shapes: Sequence[SvgShape], mesh: Mesh, vertices: np.ndarray) -> list[np.ndarray]:
    """Each shape's points carried by the deformed mesh.

    Parameters
    ----------
    shapes : sequence of SvgShape
        The clipart's shapes, in the order the mesh binding was built from.
    mesh : Mesh
        Rest mesh with its point binding.
    vertices : np.ndarray
        ``(V, 2)`` deformed vertex positions (canvas pixels).

    Returns
    -------
    list of np.ndarray
        ``(P_k, 2)`` float64 points of shape ``k``; at ``vertices = mesh.vertices``
        the shapes' own points (up to the binding's rounding).
    """
    offsets = _check_binding(shapes, mesh)
    pts = mesh.bound_points(_check_vertices(vertices, mesh, frames=False))
    return [pts[offsets[k] : offsets[k + 1]] for k in range(len(shapes))]


def frame_svg_string(shapes: Sequence[SvgShape], mesh: Mesh, vertices: np.ndarray, size: int,
                     precision: int = FRAME_PRECISION, source: SvgSource | None = None) -> str:
    """One frame as a standalone SVG document (``size × size`` canvas).

    ``vertices`` is ``(V, 2)``; see :func:`deformed_shape_points`. With the
    clipart's ``source`` document the frame keeps all of its paint (gradients
    moved with their parts, clip paths, masks, filters, opacity:
    :mod:`flexiclip.export.svg_paint`); without it, flat paths.
    """
    points = deformed_shape_points(shapes, mesh, vertices)
    if source is None:
        return shapes_to_svg_string(shapes, size, points=points, precision=precision)
    from flexiclip.export.svg_paint import frame_root, plan_paint

    v = _check_vertices(vertices, mesh, frames=False)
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
    shapes : sequence of SvgShape
        The clipart's shapes (paint attributes are kept).
    mesh : Mesh
        Rest mesh with its point binding.
    vertices : np.ndarray
        ``(N, V, 2)`` deformed vertices per frame.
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
    v, offsets, pts = bound_frame_points(shapes, mesh, vertices)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    digits = max(3, len(str(len(v) - 1)))
    paths = []
    texts: list[str]
    if source is None:
        texts = [frame_svg_string(shapes, mesh, frame, size, precision) for frame in v]
    else:
        from flexiclip.export.svg_paint import frame_root, plan_paint

        plan = plan_paint(source, shapes, [pts[:, offsets[k]:offsets[k + 1]] for k in range(len(shapes))], precision,
                          (mesh.vertices, v))
        texts = [to_string(source.canvas_document(size, frame_root(source, plan, i)[0])) for i in range(len(v))]
    for i, text in enumerate(texts):
        path = folder / f"frame_{i:0{digits}d}.svg"
        atomic_write_text(path, text)
        paths.append(path)
    return paths
