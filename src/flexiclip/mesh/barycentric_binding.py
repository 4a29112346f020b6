"""Binding points to the mesh triangles that contain them."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from flexiclip.errors import MeshError

#: Largest ``(points x faces)`` block evaluated at once by the brute-force fallback.
_BLOCK = 2_000_000


def barycentric_binding(
    points: np.ndarray,
    vertices: np.ndarray,
    faces: np.ndarray,
    candidate_faces: np.ndarray | None = None,
    neighbours: int = 8,
    tolerance: float = 1e-7,
) -> tuple[np.ndarray, np.ndarray]:
    """Face and barycentric coordinates of each point, vectorised.

    For every point the ``neighbours`` faces with the nearest centroids
    (KD-tree) are tried at once and the face with the largest minimum
    barycentric coordinate wins, so points on an edge or a vertex get a face
    whose coordinates are all (up to rounding) non-negative. Points whose
    best candidate still has a coordinate below ``-tolerance`` are checked
    against every candidate face in memory-bounded blocks.

    Parameters
    ----------
    points : np.ndarray
        ``(P, 2)`` points to bind.
    vertices : np.ndarray
        ``(V, 2)`` mesh vertices.
    faces : np.ndarray
        ``(F, 3)`` vertex indices of the triangles.
    candidate_faces : np.ndarray, optional
        ``(C,)`` indices of the faces allowed to hold the points (e.g. one
        layer's faces); all faces when ``None``.
    neighbours : int
        Number of nearest-centroid faces tried before the brute-force fallback.
    tolerance : float
        A point counts as inside a face when its smallest barycentric
        coordinate is at least ``-tolerance``.

    Returns
    -------
    face : np.ndarray
        ``(P,)`` int64 index into ``faces``.
    bary : np.ndarray
        ``(P, 3)`` float64 coordinates summing to 1, each in
        ``[-tolerance, 1 + 2 * tolerance]``, with
        ``points == (bary[:, :, None] * vertices[faces[face]]).sum(1)`` up to rounding.

    Raises
    ------
    MeshError
        If a point lies in no candidate face, or there are no usable faces.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    verts = np.asarray(vertices, dtype=np.float64)
    tris = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    cand = np.arange(len(tris), dtype=np.int64) if candidate_faces is None else np.asarray(candidate_faces, np.int64)
    if len(pts) == 0:
        return np.zeros(0, np.int64), np.zeros((0, 3), np.float64)
    corners = verts[tris[cand]]  # (C, 3, 2)
    origin = corners[:, 0]
    e1 = corners[:, 1] - origin
    e2 = corners[:, 2] - origin
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    usable = np.abs(det) > 1e-300
    if not usable.any():
        raise MeshError("no usable mesh triangles to bind the clipart points to")

    tree = cKDTree(corners.mean(axis=1))
    k = int(min(max(neighbours, 1), len(cand)))
    _, near = tree.query(pts, k=k)
    near = np.asarray(near, dtype=np.int64).reshape(len(pts), k)  # (P, k) rows of cand
    bary = _barycentrics(pts[:, None, :], origin[near], e1[near], e2[near], det[near])  # (P, k, 3)
    score = np.where(usable[near], bary.min(axis=-1), -np.inf)
    best = score.argmax(axis=1)
    rows = np.arange(len(pts))
    local = near[rows, best]
    out_bary = bary[rows, best]
    best_score = score[rows, best]

    stragglers = np.flatnonzero(best_score < -tolerance)
    chunk = max(1, _BLOCK // len(cand))
    for start in range(0, len(stragglers), chunk):
        sel = stragglers[start : start + chunk]
        b = _barycentrics(pts[sel, None, :], origin[None], e1[None], e2[None], det[None])  # (S, C, 3)
        s = np.where(usable[None], b.min(axis=-1), -np.inf)
        j = s.argmax(axis=1)
        local[sel] = j
        out_bary[sel] = b[np.arange(len(sel)), j]
        best_score[sel] = s[np.arange(len(sel)), j]

    outside = np.flatnonzero(best_score < -tolerance)
    if len(outside):
        x, y = pts[outside[0]]
        raise MeshError(f"point ({x:.3f}, {y:.3f}) lies outside the mesh ({len(outside)} such points)")
    return cand[local], out_bary


def _barycentrics(
    p: np.ndarray, origin: np.ndarray, e1: np.ndarray, e2: np.ndarray, det: np.ndarray
) -> np.ndarray:
    """Barycentric coordinates ``(..., 3)`` of ``p`` in triangles ``origin + [0, e1, e2]``.

    ``p``, ``origin``, ``e1`` and ``e2`` broadcast to ``(..., 2)``; ``det`` to
    ``(...)`` is ``cross(e1, e2)``.
    """
    d = p - origin
    with np.errstate(divide="ignore", invalid="ignore"):
        l1 = (d[..., 0] * e2[..., 1] - d[..., 1] * e2[..., 0]) / det
        l2 = (e1[..., 0] * d[..., 1] - e1[..., 1] * d[..., 0]) / det
    return np.stack([1.0 - l1 - l2, l1, l2], axis=-1)
