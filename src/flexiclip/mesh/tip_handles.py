"""Extra handles beyond the last keypoint of a part, so a hand, a fin or a head turns with its bone."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from flexiclip.mesh.cut_contacts import segment_distance

__all__ = ["tip_handles"]

#: A region is worth a handle when it reaches this far beyond its tip, as a share of the bone.
MIN_REACH = 0.3


def tip_handles(vertices: np.ndarray, keypoints: np.ndarray, edges: np.ndarray,
                tips: Sequence[tuple[int, tuple[int, ...]]]) -> list[tuple[int, int, tuple[int, int]]]:
    """One handle per part tip whose region reaches beyond the tip keypoint.

    For a tip keypoint ``k`` whose last bone starts at ``p`` (the mean of the given
    keypoints, e.g. an elbow, or the neck between the shoulders for a head), the handle
    is the mesh vertex farthest beyond ``k`` along the bone (at least ``MIN_REACH`` of the
    bone's length past it, within 1.5 bone lengths of ``k``, and closer to a bone that
    ends at ``k`` than to any other). It follows ``k`` and turns with the bone
    (:func:`~flexiclip.mesh.handle_targets.handle_targets`), so the part's end moves
    rigidly instead of stretching.

    Parameters
    ----------
    vertices : np.ndarray
        ``(V, 2)`` one layer's mesh vertices.
    keypoints : np.ndarray
        ``(M, 2)`` all keypoints.
    edges : np.ndarray
        ``(E, 2)`` skeleton edges (all keypoints' indices).
    tips : sequence of (int, tuple of int)
        ``(k, parent keypoints)`` per part (one or two parent keypoints).

    Returns
    -------
    list of (int, int, (int, int))
        ``(vertex, keypoint, parent pair)``; the pair is padded with ``-1``.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    keypoints = np.asarray(keypoints, dtype=np.float64)
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    if len(vertices) == 0 or len(edges) == 0:
        return []
    nearest = segment_distance(vertices, keypoints[edges[:, 0]], keypoints[edges[:, 1]]).argmin(axis=1)
    out: list[tuple[int, int, tuple[int, int]]] = []
    for k, parent in tips:
        if not parent or len(parent) > 2:
            continue
        base = keypoints[list(parent)].mean(axis=0)
        bone = keypoints[k] - base
        length = float(np.linalg.norm(bone))
        if length < 1e-6:
            continue
        u = bone / length
        rel = vertices - keypoints[k]
        along = rel @ u
        near_k = np.isin(nearest, np.flatnonzero((edges == k).any(axis=1)))
        ok = (along > MIN_REACH * length) & (np.linalg.norm(rel, axis=1) < 1.5 * length) & near_k
        if ok.any():
            v = int(np.flatnonzero(ok)[np.argmax(along[ok])])
            pair = (int(parent[0]), int(parent[1]) if len(parent) == 2 else -1)
            out.append((v, int(k), pair))
    return out
