"""Simplifying a skeleton graph into a keypoint graph of a chosen size.

Spurs of boundary noise are pruned, short branches contracted, loops split so that
every edge joins two distinct keypoints, then the node count is brought into a range
(:func:`control_count`). Every function edits the :class:`SkeletonGraph` in place.
"""

from __future__ import annotations

import numpy as np

from flexiclip.rig.skeleton_graph import SkeletonGraph


def prune_spurs(graph: SkeletonGraph, edt: np.ndarray, min_len: float, radius_factor: float) -> None:
    """Remove end branches at junctions shorter than ``min_len`` or ``radius_factor`` × local radius."""
    changed = True
    while changed:
        changed = False
        for b in sorted(graph.blen, key=graph.blen.__getitem__):
            if b not in graph.br:
                continue
            u, v, _ = graph.br[b]
            for leaf, root in ((u, v), (v, u)):
                if leaf != root and graph.degree(leaf) == 1 and graph.degree(root) >= 3:
                    if graph.blen[b] < max(min_len, radius_factor * edt[graph.pos[root]]):
                        graph.contract(b)
                        changed = True
                        break
        graph.simplify()


def contract_below(graph: SkeletonGraph, min_len: float) -> None:
    """Contract branches shorter than ``min_len``, shortest first."""
    while graph.br:
        b = graph.shortest()
        if graph.blen[b] >= min_len:
            return
        graph.contract(b)
        graph.simplify()


def split_loops(graph: SkeletonGraph) -> None:
    """Split self-loops in three and all but the shortest of parallel branches in two."""
    for b in [b for b, (u, v, _) in graph.br.items() if u == v]:
        if not graph.split(b, (1 / 3, 2 / 3)):
            graph.remove_branch(b)
    groups: dict[tuple[int, int], list[int]] = {}
    for b, (u, v, _) in graph.br.items():
        groups.setdefault((min(u, v), max(u, v)), []).append(b)
    for bs in groups.values():
        for b in sorted(bs, key=graph.blen.__getitem__)[1:]:
            graph.split(b)


def control_count(
    graph: SkeletonGraph,
    min_keypoints: int,
    max_keypoints: int,
    lab: np.ndarray,
    edt: np.ndarray,
    keep: list[int],
    split_len: float,
) -> None:
    """Bring the node count into ``[min_keypoints, max_keypoints]``.

    Contract the shortest branch while there are too many nodes; split the longest
    branch at its middle while it is longer than ``split_len`` (or the count is below
    ``min_keypoints``) and there is room; a skeleton too small to split gets
    protected interior nodes by farthest-point sampling over the pixels of the kept
    components ``keep`` of ``lab`` at least 30 % as thick (``edt``) as the thickest.
    """
    lo, hi = min(min_keypoints, max_keypoints), max_keypoints
    while len(graph.pos) > hi and graph.br:
        graph.contract(graph.shortest())
    while len(graph.pos) < hi and graph.br:
        b = max(graph.blen, key=graph.blen.__getitem__)
        long_enough = graph.blen[b] > split_len
        if not (long_enough or len(graph.pos) < lo) or not graph.split(b):
            break
    while len(graph.pos) < lo:  # skeleton too small to split: farthest interior points
        inside = np.isin(lab, keep) & (edt >= max(1.0, 0.3 * edt.max()))
        rr, cc = np.nonzero(inside)
        nodes = list(graph.pos)
        pts = np.array([graph.pos[n] for n in nodes], dtype=np.float64)
        d = np.hypot(rr[:, None] - pts[None, :, 0], cc[:, None] - pts[None, :, 1])
        i = int(np.argmax(d.min(axis=1)))
        if d[i].min() < 1.0:
            break
        p = (int(rr[i]), int(cc[i]))
        same = [k for k, n in enumerate(nodes) if graph.comp[n] == lab[p]] or list(range(len(nodes)))
        near = nodes[min(same, key=lambda k: d[i, k])]
        n = graph.add_node(p, int(lab[p]), protected=True)
        graph.add_branch(near, n, [graph.pos[near], p])
