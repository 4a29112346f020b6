"""Each SVG shape's points carried by the deformed mesh (shared by the SVG and Lottie exporters).

Every SVG anchor and control point is bound to a rest face with barycentric
coordinates (``Mesh.point_face`` / ``Mesh.point_bary``); moving the mesh moves
the points. The binding holds the shapes' points one shape after the other, in
shape order.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from flexiclip.errors import MeshError
from flexiclip.mesh.mesh import Mesh
from flexiclip.svg.shape import SvgShape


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


def per_shape(points: np.ndarray, offsets: np.ndarray) -> list[np.ndarray]:
    """``(..., P, 2)`` points of all shapes → ``(..., P_k, 2)`` per shape ``k`` (views)."""
    return [points[..., offsets[k] : offsets[k + 1], :] for k in range(len(offsets) - 1)]


def bound_frame_points(shapes: Sequence[SvgShape], mesh: Mesh,
                       vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Checked frames and every SVG point carried by them.

    Parameters
    ----------
    shapes : sequence of SvgShape
        The clipart's shapes, in the order the mesh binding was built from.
    mesh : Mesh
        Rest mesh with its point binding.
    vertices : np.ndarray
        ``(N, V, 2)`` deformed vertices per frame (canvas pixels).

    Returns
    -------
    tuple of np.ndarray
        ``(N, V, 2)`` float64 vertices, ``(K + 1,)`` offsets of each shape's points and
        ``(N, P, 2)`` bound points of all shapes (:func:`per_shape` splits them).

    Raises
    ------
    ValueError
        ``vertices`` of the wrong shape or not finite.
    MeshError
        A mesh binding that does not hold the shapes' points.
    """
    v = _check_vertices(vertices, mesh, frames=True)
    offsets = _check_binding(shapes, mesh)
    return v, offsets, mesh.bound_points(v)


def deformed_shape_points(shapes: Sequence[SvgShape], mesh: Mesh, vertices: np.ndarray) -> list[np.ndarray]:
    """Each shape's points carried by one deformed mesh.

    ``shapes`` and ``mesh`` as in :func:`bound_frame_points`; ``vertices`` is
    ``(V, 2)``, one frame.

    Returns
    -------
    list of np.ndarray
        ``(P_k, 2)`` float64 points of shape ``k``; at ``vertices = mesh.vertices``
        the shapes' own points (up to the binding's rounding).
    """
    offsets = _check_binding(shapes, mesh)
    return per_shape(mesh.bound_points(_check_vertices(vertices, mesh, frames=False)), offsets)
