"""Poses as a root and bone angles on a spanning tree of the skeleton (and back).

A pose of ``M`` keypoints is written as, per connected component of the skeleton,
the position of one *root* keypoint plus, for every other keypoint ``j``, the
angle and length of the tree bone from its parent ``p(j)`` to ``j``. Forward
kinematics rebuilds the pose exactly. Interpolating these numbers instead of
positions keeps every tree bone at its length between two poses that agree on it.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["BoneTree", "bone_tree", "pose_to_angles", "angles_to_pose"]


@dataclass(frozen=True)
class BoneTree:
    """A breadth-first spanning forest of a skeleton.

    Attributes
    ----------
    order : np.ndarray
        ``(M,)`` int64, every keypoint once; a parent always comes before its children.
    parent : np.ndarray
        ``(M,)`` int64, the tree parent of each keypoint, ``-1`` for a root.
    """

    order: np.ndarray
    parent: np.ndarray

    @property
    def roots(self) -> np.ndarray:
        """``(R,)`` the root keypoints, one per connected component."""
        roots: np.ndarray = self.order[self.parent[self.order] < 0]
        return roots

    @property
    def children(self) -> np.ndarray:
        """``(M − R,)`` the non-root keypoints in :attr:`order`."""
        kids: np.ndarray = self.order[self.parent[self.order] >= 0]
        return kids


def _neighbours(edges: np.ndarray, num_keypoints: int) -> list[list[int]]:
    adj: list[list[int]] = [[] for _ in range(num_keypoints)]
    for a, b in np.asarray(edges, dtype=np.int64).reshape(-1, 2):
        if a != b:
            adj[int(a)].append(int(b))
            adj[int(b)].append(int(a))
    return [sorted(set(n)) for n in adj]


def _bfs_depths(adj: list[list[int]], start: int) -> dict[int, int]:
    depth = {start: 0}
    queue = deque([start])
    while queue:
        v = queue.popleft()
        for w in adj[v]:
            if w not in depth:
                depth[w] = depth[v] + 1
                queue.append(w)
    return depth


def bone_tree(edges: np.ndarray, num_keypoints: int) -> BoneTree:
    """The spanning forest rooted at each component's graph centre.

    The root of a component is its keypoint of least eccentricity (the most
    central one: a pelvis or chest rather than a hand), ties broken by degree then
    index, so chains from the root are as short as they can be.

    Parameters
    ----------
    edges : np.ndarray
        ``(E, 2)`` int, skeleton edges between keypoints ``0 … M−1``.
    num_keypoints : int
        ``M``.

    Returns
    -------
    BoneTree
        ``order`` and ``parent`` int64 (also for ``M = 0``); a root's parent is ``-1``.
    """
    adj = _neighbours(edges, num_keypoints)
    parent = np.full(num_keypoints, -1, dtype=np.int64)
    order: list[int] = []
    seen = np.zeros(num_keypoints, dtype=bool)
    for first in range(num_keypoints):
        if seen[first]:
            continue
        component = sorted(_bfs_depths(adj, first))
        ecc = {v: max(_bfs_depths(adj, v).values()) for v in component}
        root = min(component, key=lambda v: (ecc[v], -len(adj[v]), v))
        queue = deque([root])
        seen[root] = True
        while queue:
            v = queue.popleft()
            order.append(v)
            for w in adj[v]:
                if not seen[w]:
                    seen[w] = True
                    parent[w] = v
                    queue.append(w)
    return BoneTree(np.asarray(order, dtype=np.int64), parent)


def pose_to_angles(poses: np.ndarray, tree: BoneTree) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roots, bone angles and bone lengths of poses.

    Parameters
    ----------
    poses : np.ndarray
        ``(K, M, 2)`` keypoints.
    tree : BoneTree
        From :func:`bone_tree`.

    Returns
    -------
    roots : np.ndarray
        ``(K, R, 2)`` the root keypoints' positions (``R`` = :attr:`BoneTree.roots`).
        All three are float64, whatever the poses' dtype (the angles computed in float64).
    angles : np.ndarray
        ``(K, C)`` ``atan2`` of each child's bone ``x_j − x_{p(j)}`` in ``(−π, π]``,
        ``C`` = :attr:`BoneTree.children` in that order.
    lengths : np.ndarray
        ``(K, C)`` the bones' lengths.
    """
    poses = np.asarray(poses, dtype=np.float64)
    kids = tree.children
    bone = poses[:, kids] - poses[:, tree.parent[kids]]
    return poses[:, tree.roots], np.arctan2(bone[..., 1], bone[..., 0]), np.linalg.norm(bone, axis=-1)


def angles_to_pose(roots: np.ndarray, angles: np.ndarray, lengths: np.ndarray, tree: BoneTree) -> np.ndarray:
    """Forward kinematics: the inverse of :func:`pose_to_angles`.

    Parameters
    ----------
    roots : np.ndarray
        ``(P, R, 2)``.
    angles, lengths : np.ndarray
        ``(P, C)`` each (angles in radians, any winding).
    tree : BoneTree

    Returns
    -------
    np.ndarray
        ``(P, M, 2)`` float64 poses.
    """
    roots = np.asarray(roots, dtype=np.float64)
    out = np.zeros((roots.shape[0], len(tree.order), 2))
    out[:, tree.roots] = roots
    kids = tree.children
    step = np.stack([np.cos(angles), np.sin(angles)], axis=-1) * np.asarray(lengths)[..., None]
    for c, j in enumerate(kids):  # parents come first in ``order``
        out[:, j] = out[:, tree.parent[j]] + step[:, c]
    return out
