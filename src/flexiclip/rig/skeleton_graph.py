"""Skeleton graph of a silhouette: nodes are skeleton pixels, branches the pixel chains between them.

:func:`trace_skeleton` turns the pixels of a medial-axis skeleton into a
:class:`SkeletonGraph` (end points and junctions are nodes); the graph's edits
(:meth:`~SkeletonGraph.contract`, :meth:`~SkeletonGraph.split`,
:meth:`~SkeletonGraph.simplify`) keep every branch a chain of skeleton pixels, so
every node stays inside the silhouette. Used by :mod:`flexiclip.rig.auto_rig`.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

_N8 = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


class SkeletonGraph:
    """Skeleton graph: nodes are grid pixels, branches are pixel chains between nodes.

    ``br[b] = (u, v, path)`` with ``path`` the ``(row, col)`` pixels from node
    ``u`` to node ``v``; ``inc[n]`` the branches at node ``n``; ``blen[b]`` the
    branch's arc length in grid pixels.
    """

    def __init__(self) -> None:
        self.pos: dict[int, tuple[int, int]] = {}
        self.comp: dict[int, int] = {}
        self.protected: set[int] = set()
        self.br: dict[int, tuple[int, int, list[tuple[int, int]]]] = {}
        self.blen: dict[int, float] = {}
        self.inc: dict[int, set[int]] = {}
        self._next = 0

    def add_node(self, p: tuple[int, int], comp: int, protected: bool = False) -> int:
        """A new node at grid pixel ``p`` (row, col) of component ``comp``; its id."""
        self._next += 1
        self.pos[self._next], self.comp[self._next], self.inc[self._next] = p, comp, set()
        if protected:
            self.protected.add(self._next)
        return self._next

    def remove_node(self, n: int) -> None:
        """Remove node ``n`` and its branches."""
        for b in list(self.inc[n]):
            self.remove_branch(b)
        del self.pos[n], self.inc[n]
        self.protected.discard(n)

    def add_branch(self, u: int, v: int, path: list[tuple[int, int]]) -> None:
        """A new branch from node ``u`` to node ``v`` along ``path`` (grid pixels)."""
        self._next += 1
        d = np.diff(np.asarray(path, dtype=np.float64), axis=0)
        self.br[self._next], self.blen[self._next] = (u, v, path), float(np.hypot(d[:, 0], d[:, 1]).sum())
        self.inc[u].add(self._next)
        self.inc[v].add(self._next)

    def remove_branch(self, b: int) -> tuple[int, int, list[tuple[int, int]]]:
        """Remove branch ``b``; its ``(u, v, path)``."""
        u, v, path = self.br.pop(b)
        del self.blen[b]
        self.inc[u].discard(b)
        self.inc[v].discard(b)
        return u, v, path

    def degree(self, n: int) -> int:
        """Branch ends at node ``n`` (a self-loop counts twice)."""
        return sum((self.br[b][0] == n) + (self.br[b][1] == n) for b in self.inc[n])

    def shortest(self) -> int:
        """Id of the shortest branch."""
        return min(self.blen, key=self.blen.__getitem__)

    def _oriented(self, b: int, start: int) -> tuple[int, list[tuple[int, int]]]:
        """(other end, path starting at node ``start``) of branch ``b``."""
        u, v, path = self.br[b]
        return (v, path) if u == start else (u, path[::-1])

    def simplify(self) -> None:
        """Dissolve unprotected nodes of degree 2 (two distinct branches) into one branch."""
        for n in list(self.pos):
            if n in self.protected or len(self.inc[n]) != 2 or self.degree(n) != 2:
                continue
            a, b = self.inc[n]
            (x, pa), (y, pb) = self._oriented(a, n), self._oriented(b, n)
            self.remove_node(n)
            self.add_branch(x, y, pa[::-1] + pb[1:])

    def contract(self, b: int) -> None:
        """Collapse branch ``b``: a leaf end disappears, otherwise the weaker end merges into the other."""
        u, v, path = self.remove_branch(b)
        if u == v:
            return
        du, dv = self.degree(u), self.degree(v)
        if dv == 0 or du == 0:  # a leaf end disappears
            keep, gone = (u, v) if dv == 0 else (v, u)
        else:  # keep the better connected (or protected) node
            keep, gone = (u, v) if (du, u in self.protected) >= (dv, v in self.protected) else (v, u)
        link = path if path[0] == self.pos[keep] else path[::-1]
        moved = [self._oriented(c, gone) for c in self.inc[gone]]
        self.remove_node(gone)
        for other, p in moved:
            if other not in (gone, keep):  # loops and parallel branches collapse
                self.add_branch(keep, other, link + p[1:])

    def split(self, b: int, fractions: tuple[float, ...] = (0.5,)) -> bool:
        """Add protected nodes at arc-length ``fractions`` of branch ``b``; False if too short."""
        u, v, path = self.br[b]
        steps = np.hypot(*np.diff(np.asarray(path, dtype=np.float64), axis=0).T) if len(path) > 1 else np.zeros(0)
        arc = np.concatenate([[0.0], np.cumsum(steps)])
        cuts = sorted({int(np.argmin(np.abs(arc - f * arc[-1]))) for f in fractions} - {0, len(path) - 1})
        if not cuts:
            return False
        self.remove_branch(b)
        prev, start = u, 0
        for k in cuts:
            n = self.add_node(path[k], self.comp[u], protected=True)
            self.add_branch(prev, n, path[start : k + 1])
            prev, start = n, k
        self.add_branch(prev, v, path[start:])
        return True


def trace_skeleton(skel: np.ndarray, lab: np.ndarray, edt: np.ndarray, keep: list[int]) -> SkeletonGraph:
    """Pixel skeleton → graph with end points / junction clusters as nodes.

    Parameters
    ----------
    skel : np.ndarray
        ``(g, g)`` bool skeleton pixels.
    lab : np.ndarray
        ``(g, g)`` int component labels of the silhouette (0 outside).
    edt : np.ndarray
        ``(g, g)`` float distance of each pixel to the outside (local half-thickness).
    keep : list of int
        Labels of the components that get keypoints.

    Returns
    -------
    SkeletonGraph
        Nodes at end points, junction clusters (each at its thickest pixel) and one
        per pure cycle or skeleton-less kept component; degree-2 nodes dissolved.
    """
    graph = SkeletonGraph()
    g = skel.shape[0]
    pad = np.pad(skel, 1).astype(np.int32)
    deg = ndimage.convolve(pad, np.array([[1, 1, 1], [1, 0, 1], [1, 1, 1]]), mode="constant")[1:-1, 1:-1] * skel
    node_mask = skel & (deg != 2)
    clusters, _ = ndimage.label(node_mask, structure=np.ones((3, 3)))
    node_of = np.zeros(skel.shape, dtype=np.int64)
    for k, sl in enumerate(ndimage.find_objects(clusters), start=1):
        rr, cc = np.nonzero(clusters[sl] == k)
        rr, cc = rr + sl[0].start, cc + sl[1].start
        i = int(np.argmax(edt[rr, cc] - 1e-3 * np.hypot(rr - rr.mean(), cc - cc.mean())))
        node_of[rr, cc] = graph.add_node((int(rr[i]), int(cc[i])), int(lab[rr[i], cc[i]]))
    visited = np.zeros(skel.shape, dtype=bool)
    seen_pairs: set[tuple[tuple[int, int], tuple[int, int]]] = set()

    def neighbours(r: int, c: int) -> list[tuple[int, int]]:
        return [(r + dr, c + dc) for dr, dc in _N8 if 0 <= r + dr < g and 0 <= c + dc < g and skel[r + dr, c + dc]]

    def walk(start: tuple[int, int], first: tuple[int, int]) -> None:
        path, prev, cur = [start, first], start, first
        while not node_of[cur]:
            visited[cur] = True
            nxt = [q for q in neighbours(*cur) if q != prev and q not in path[-3:]]
            if not nxt:
                break
            prev, cur = cur, min(nxt, key=lambda q: (not node_of[q], abs(q[0] - cur[0]) + abs(q[1] - cur[1])))
            if visited[cur] and not node_of[cur]:
                break
            path.append(cur)
        u, v = int(node_of[start]), int(node_of[cur])
        if v and (u != v or len(path) > 4):
            graph.add_branch(u, v, path)

    def trace_from(p: tuple[int, int]) -> None:
        for q in neighbours(*p):
            if node_of[q] and node_of[q] != node_of[p]:
                key = (min(p, q), max(p, q))
                if key not in seen_pairs:
                    seen_pairs.add(key)
                    graph.add_branch(int(node_of[p]), int(node_of[q]), [p, q])
            elif not node_of[q] and not visited[q]:
                walk(p, q)

    for r, c in zip(*np.nonzero(node_mask)):
        trace_from((int(r), int(c)))
    for r, c in zip(*np.nonzero(skel & ~visited & ~node_mask)):  # pure cycles, no node on them
        if not visited[r, c]:
            p = (int(r), int(c))
            node_of[p] = graph.add_node(p, int(lab[p]))
            trace_from(p)
    for comp in keep:  # a component whose skeleton vanished still gets one keypoint
        if comp not in graph.comp.values():
            r, c = np.unravel_index(np.argmax(np.where(lab == comp, edt, -1.0)), lab.shape)
            graph.add_node((int(r), int(c)), comp)
    graph.simplify()
    return graph
