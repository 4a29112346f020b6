"""Consistency checks of a :class:`~flexiclip.rig.rig.Rig` against its clipart."""

from __future__ import annotations

import numpy as np

from flexiclip.errors import RigError
from flexiclip.rig.rig import Rig

#: Two keypoints closer than this (canvas pixels) count as duplicates: the mesh
#: puts one vertex on every keypoint, so they would collapse into one.
DUPLICATE_TOLERANCE_PX = 1e-3


def validate_rig(rig: Rig, size: int, num_shapes: int) -> None:
    """Raise :class:`RigError` (one line) when ``rig`` cannot drive the clipart.

    Parameters
    ----------
    rig : Rig
        Keypoints ``(M, 2)`` in canvas pixels, edges ``(E, 2)``, layers.
    size : int
        Canvas side in pixels; keypoints must lie in ``[0, size]²``.
    num_shapes : int
        Number of vector shapes of the clipart (0 for raster input); layer
        shape indices must lie in ``[0, num_shapes)``.

    Raises
    ------
    RigError
        For zero keypoints, a keypoint array that is not ``(M, 2)``,
        non-finite or out-of-canvas keypoints, duplicate keypoints (closer
        than :data:`DUPLICATE_TOLERANCE_PX`), edges that are not ``(E, 2)``
        integers, name a missing keypoint or join a keypoint to itself,
        layer shape/keypoint indices out of range, and a shape listed in two
        layers (a keypoint may be shared by layers, a shape may not).
    """
    kp = np.asarray(rig.keypoints)
    if kp.ndim != 2 or kp.shape[1] != 2:
        raise RigError(f"rig keypoints must be an (M, 2) array of x, y pixels, got shape {kp.shape}")
    m = kp.shape[0]
    if m == 0:
        raise RigError("rig has zero keypoints; give a keypoint file with at least one point or use the automatic rig")
    if not np.issubdtype(kp.dtype, np.number):
        raise RigError(f"rig keypoints must be numbers, got dtype {kp.dtype}")
    kp = kp.astype(np.float64)
    bad = np.flatnonzero(~np.isfinite(kp).all(axis=1))
    if bad.size:
        raise RigError(f"keypoint {bad[0]} is not finite ({kp[bad[0]].tolist()}); fix the keypoint file")
    outside = np.flatnonzero(((kp < 0) | (kp > size)).any(axis=1))
    if outside.size:
        i = int(outside[0])
        raise RigError(
            f"keypoint {i} at ({kp[i, 0]:.2f}, {kp[i, 1]:.2f}) is outside the {size}x{size} canvas; "
            "check that the keypoint file matches the clipart"
        )
    from scipy.spatial import cKDTree  # here: check_edges, which the run's writers use, needs none of it

    pairs = sorted(cKDTree(kp).query_pairs(DUPLICATE_TOLERANCE_PX)) if m > 1 else []
    if pairs:
        i, j = pairs[0]
        raise RigError(f"keypoints {i} and {j} are duplicates at ({kp[i, 0]:.2f}, {kp[i, 1]:.2f}); remove one")
    check_edges(rig.edges, m)
    owner: dict[int, int] = {}
    for n, layer in enumerate(rig.layers):
        label = f"layer {n} ({layer.name!r})"
        _check_ids(layer.shape_ids, num_shapes, f"{label} shape index", "shapes")
        _check_ids(layer.keypoint_ids, m, f"{label} keypoint index", "keypoints")
        for s in layer.shape_ids:
            if owner.setdefault(int(s), n) != n:
                raise RigError(f"shape {s} is in both layer {owner[int(s)]} and layer {n}; "
                               "a shape belongs to one layer")


def check_edges(edges: np.ndarray, num_keypoints: int) -> None:
    """Raise :class:`RigError` unless ``edges`` is ``(E, 2)`` integers in range, no self-loops.

    Parameters
    ----------
    edges : np.ndarray
        ``(E, 2)`` 0-based keypoint index pairs.
    num_keypoints : int
        Number of keypoints ``M``.
    """
    e = np.asarray(edges)
    if e.size == 0:
        return
    if e.ndim != 2 or e.shape[1] != 2:
        raise RigError(f"skeleton edges must be an (E, 2) array of keypoint index pairs, got shape {e.shape}")
    if not np.issubdtype(e.dtype, np.integer):
        raise RigError(f"skeleton edges must be integer keypoint indices, got dtype {e.dtype}")
    bad = np.flatnonzero(((e < 0) | (e >= num_keypoints)).any(axis=1))
    if bad.size:
        k = int(bad[0])
        raise RigError(
            f"skeleton edge {k} ({e[k, 0]}, {e[k, 1]}) has a bad keypoint index "
            f"(the rig has {num_keypoints} keypoints, indices 0..{num_keypoints - 1})"
        )
    loops = np.flatnonzero(e[:, 0] == e[:, 1])
    if loops.size:
        k = int(loops[0])
        raise RigError(f"skeleton edge {k} joins keypoint {e[k, 0]} to itself; remove the self-loop")


def _check_ids(ids: list[int], count: int, what: str, noun: str) -> None:
    """Raise :class:`RigError` unless every id is an integer in ``[0, count)``."""
    for v in ids:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
            raise RigError(f"{what} {v!r} is not an integer")
        if not 0 <= v < count:
            raise RigError(f"{what} {v} is out of range (0-based, the clipart has {count} {noun})")
