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

import numpy as np

__all__ = ["Limb", "skeleton_adjacency", "limb_chains", "rotate_about"]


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
    if one:
        out = out[0]
    return out
