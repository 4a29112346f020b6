"""Editing a rig by clicks: pick, move, add and remove keypoints.

All functions return a new :class:`~flexiclip.rig.rig.Rig` (the input is not
modified); coordinates are canvas pixels.
"""

from __future__ import annotations

import numpy as np

from flexiclip.errors import RigError
from flexiclip.rig.rig import Layer, Rig

#: A click selects the nearest keypoint within this many canvas pixels.
PICK_RADIUS_PX = 14.0


def nearest_keypoint(points: np.ndarray, xy: tuple[float, float], radius: float = PICK_RADIUS_PX) -> int | None:
    """Index of the point of ``points`` ``(M, 2)`` nearest to ``xy``, or None beyond ``radius``."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if not len(pts):
        return None
    d = np.linalg.norm(pts - np.asarray(xy, dtype=np.float64), axis=1)
    i = int(np.argmin(d))
    return i if d[i] <= radius else None


def _copy(rig: Rig, keypoints: np.ndarray, edges: np.ndarray, layers: list[Layer]) -> Rig:
    kp = np.asarray(keypoints, dtype=np.float64).reshape(-1, 2)
    return Rig(keypoints=kp, edges=np.asarray(edges, dtype=np.int64).reshape(-1, 2), layers=layers, source="json",
               origin=edited_origin(rig.origin, len(kp)))


def edited_origin(origin: str, count: int) -> str:
    """The origin line of a rig edited in the page, naming what it was edited from:
    ``"13 keypoints (edited in the page) from a_keypoint.svg + a_skeleton.txt (AniClipart files)"``."""
    first = origin.split(" (edited in the page) from ", 1)[-1]  # an edit of an edit names the first source
    if first.startswith("automatic"):
        first = "the automatic rig"
    elif " keypoints from " in first:
        first = first.split(" keypoints from ", 1)[1]
    edited = f"{count} keypoints (edited in the page)"
    return f"{edited} from {first}" if first else edited


def move_keypoint(rig: Rig, index: int, xy: tuple[float, float]) -> Rig:
    """The rig with keypoint ``index`` at ``xy``."""
    kp = np.array(rig.keypoints, dtype=np.float64)
    if not 0 <= index < len(kp):
        raise RigError(f"keypoint {index} does not exist (the rig has {len(kp)})")
    kp[index] = xy
    return _copy(rig, kp, rig.edges, [Layer(L.name, list(L.shape_ids), list(L.keypoint_ids)) for L in rig.layers])


def add_keypoint(rig: Rig, xy: tuple[float, float]) -> Rig:
    """The rig with a new last keypoint at ``xy``, joined by a bone to the nearest keypoint
    (and put in that keypoint's layers)."""
    kp = np.asarray(rig.keypoints, dtype=np.float64)
    new = len(kp)
    edges = np.asarray(rig.edges, dtype=np.int64).reshape(-1, 2)
    layers = [Layer(L.name, list(L.shape_ids), list(L.keypoint_ids)) for L in rig.layers]
    if new:
        near = int(np.argmin(np.linalg.norm(kp - np.asarray(xy, dtype=np.float64), axis=1)))
        edges = np.concatenate([edges, [[near, new]]])
        for layer in layers:
            if near in layer.keypoint_ids:
                layer.keypoint_ids.append(new)
    return _copy(rig, np.concatenate([kp, [xy]]), edges, layers)


def remove_keypoint(rig: Rig, index: int) -> Rig:
    """The rig without keypoint ``index``; its bones are replaced by bones from its first
    neighbour to the others, so the skeleton stays connected. Higher indices shift down."""
    kp = np.asarray(rig.keypoints, dtype=np.float64)
    m = len(kp)
    if not 0 <= index < m:
        raise RigError(f"keypoint {index} does not exist (the rig has {m})")
    if m == 1:
        raise RigError("a rig needs at least one keypoint; add another before removing this one")
    edges = np.asarray(rig.edges, dtype=np.int64).reshape(-1, 2)
    touching = (edges == index).any(axis=1)
    neighbours = sorted({int(v) for e in edges[touching] for v in e if v != index})
    kept = [tuple(int(v) for v in e) for e in edges[~touching]]
    kept += [(neighbours[0], n) for n in neighbours[1:]]
    shift = lambda i: i - 1 if i > index else i  # noqa: E731
    unique = sorted({(min(shift(a), shift(b)), max(shift(a), shift(b))) for a, b in kept})
    layers = [Layer(L.name, list(L.shape_ids), [shift(k) for k in L.keypoint_ids if k != index]) for L in rig.layers]
    return _copy(rig, np.delete(kp, index, axis=0), np.asarray(unique, dtype=np.int64), layers)
