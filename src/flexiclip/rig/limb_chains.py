"""Limbs of a skeleton graph: chains of keypoints from a leaf inwards to a junction.

A *limb* starts at a leaf (skeleton degree 1) and walks inwards while the
keypoints are plain chain links (degree 2); the first keypoint of another degree
is its *base*. Every keypoint of a limb other than its base touches only limb
edges, so rotating the limb rigidly about its base keeps every skeleton edge
length, whatever cycles the rest of the skeleton has. When the whole skeleton is
one path, it is split at its middle keypoint into two limbs.
"""

from __future__ import annotations

from dataclasses import dataclass

import math

import numpy as np

__all__ = ["Limb", "skeleton_adjacency", "limb_chains", "rotate_about", "limb_length", "wave_limb"]


@dataclass(frozen=True)
class Limb:
    """One limb of a rig.

    Attributes
    ----------
    base : int
        Keypoint the limb hangs from (does not move when the limb rotates).
    chain : tuple[int, ...]
        Moving keypoints from the base outwards (``chain[0]`` next to the base,
        ``chain[-1]`` the leaf).
    """

    base: int
    chain: tuple[int, ...]

    @property
    def tip(self) -> int:
        """The leaf keypoint."""
        return self.chain[-1]


def skeleton_adjacency(edges: np.ndarray, num_keypoints: int) -> list[set[int]]:
    """Neighbour sets of the skeleton graph (self-loops and repeated edges ignored).

    Parameters
    ----------
    edges : np.ndarray
        ``(E, 2)`` 0-based keypoint pairs.
    num_keypoints : int
        ``M``.
    """
    adj: list[set[int]] = [set() for _ in range(num_keypoints)]
    for a, b in np.asarray(edges, dtype=np.int64).reshape(-1, 2):
        if a != b:
            adj[int(a)].add(int(b))
            adj[int(b)].add(int(a))
    return adj


def _walk_in(adj: list[set[int]], leaf: int) -> list[int]:
    path, prev, node = [leaf], -1, leaf
    while True:
        nxt = [j for j in sorted(adj[node]) if j != prev]
        if not nxt:
            return path
        prev, node = node, nxt[0]
        path.append(node)
        if len(adj[node]) != 2 or node == leaf:
            return path


def limb_chains(edges: np.ndarray, num_keypoints: int) -> list[Limb]:
    """Every limb of the skeleton (see the module docstring), in leaf order.

    Parameters
    ----------
    edges : np.ndarray
        ``(E, 2)`` skeleton edges.
    num_keypoints : int
        ``M``.

    Returns
    -------
    list[Limb]
        Possibly empty (a skeleton without leaves, or without edges).
    """
    adj = skeleton_adjacency(edges, num_keypoints)
    limbs: list[Limb] = []
    for leaf in (i for i, a in enumerate(adj) if len(a) == 1):
        path = _walk_in(adj, leaf)
        if len(adj[path[-1]]) == 1:  # the skeleton is one path: split it at the middle
            middle = len(path) // 2
            if path[0] < path[-1]:  # each end's half once
                limbs.append(Limb(path[middle], tuple(reversed(path[:middle]))))
                limbs.append(Limb(path[middle], tuple(path[middle + 1:])))
            continue
        limbs.append(Limb(path[-1], tuple(reversed(path[:-1]))))
    return [limb for limb in limbs if limb.chain]


def rotate_about(points: np.ndarray, centre: np.ndarray, angles: np.ndarray | float) -> np.ndarray:
    """Rotate ``(M, 2)`` points about ``centre`` by angles (radians, screen axes: y down).

    Parameters
    ----------
    points : np.ndarray
        ``(M, 2)``.
    centre : np.ndarray
        ``(2,)``.
    angles : np.ndarray or float
        ``(N,)`` angles, or one angle.

    Returns
    -------
    np.ndarray
        ``(N, M, 2)`` for an array of angles, ``(M, 2)`` for one angle. A positive
        angle turns clockwise on screen (from +x towards +y).
    """
    one = np.ndim(angles) == 0
    a = np.atleast_1d(np.asarray(angles, dtype=np.float64))
    c, s = np.cos(a), np.sin(a)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (N, 2, 2)
    centre = np.asarray(centre, dtype=np.float64)
    out: np.ndarray = np.einsum("nij,mj->nmi", rot, np.asarray(points, dtype=np.float64) - centre) + centre
    return out[0] if one else out


def limb_length(rest: np.ndarray, limb: Limb) -> float:
    """Length of a limb along its bones, base to tip (px), on ``(M, 2)`` keypoints."""
    path = np.asarray(rest, dtype=np.float64)[[limb.base, *limb.chain]]
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def wave_limb(rest: np.ndarray, limbs: list[Limb]) -> Limb:
    """A long free limb of the skeleton graph, for tests and studies that raise one.

    Among the limbs at least half as long as the longest (not an ear or a finger),
    those hanging from above the mean height of all limbs' bases (shoulders rather
    than hips) that do not point within 35° of straight up (not a head), the one
    whose tip is farthest from the keypoints' centre (fallbacks: all long limbs).

    Parameters
    ----------
    rest : np.ndarray
        ``(M, 2)`` keypoints (y down).
    limbs : list[Limb]
        Non-empty, from :func:`limb_chains`.
    """
    rest = np.asarray(rest, dtype=np.float64)
    longest = max(limb_length(rest, lb) for lb in limbs)
    long_ones = [lb for lb in limbs if limb_length(rest, lb) >= 0.5 * longest]
    level = float(np.mean([rest[lb.base, 1] for lb in long_ones]))
    upper = [lb for lb in long_ones if rest[lb.base, 1] < level - 1e-9] or long_ones

    def upright(lb: Limb) -> bool:
        d = rest[lb.tip] - rest[lb.base]
        return abs(math.atan2(d[1], d[0]) + math.pi / 2) < math.radians(35.0)

    candidates = [lb for lb in upper if not upright(lb)] or upper
    centre = rest.mean(axis=0)
    return max(candidates, key=lambda lb: (float(np.linalg.norm(rest[lb.tip] - centre)), -lb.tip))
