"""Unsigned areas of the triangles of a 2-D mesh."""

from __future__ import annotations

import numpy as np

from flexiclip.errors import MeshError


def face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area of every triangle.

    Parameters
    ----------
    vertices, faces : np.ndarray
        ``(V, 2)`` vertex positions and ``(F, 3)`` integer vertex indices; faces of either orientation.

    Returns
    -------
    np.ndarray
        ``(F,)`` float64, strictly positive areas.

    Raises
    ------
    MeshError
        If a triangle is degenerate (zero area relative to the mesh size).
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    e1 = v[f[:, 1]] - v[f[:, 0]]
    e2 = v[f[:, 2]] - v[f[:, 0]]
    areas = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    scale = float(np.ptp(v, axis=0).max()) if v.size else 0.0
    tiny = 1e-12 * max(scale, 1e-300) ** 2
    if f.shape[0] and not np.all(areas > tiny):
        bad = int(np.argmin(areas))
        raise MeshError(
            f"mesh face {bad} is degenerate (zero area); re-mesh with a quality constraint"
        )
    return areas
