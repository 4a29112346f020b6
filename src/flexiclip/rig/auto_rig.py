"""Automatic rig from a silhouette: medial-axis skeleton → keypoint graph.

Steps (lengths are fractions of the canvas ``size``):

1. Threshold the coverage ``alpha`` and reduce it to a working grid of about
   canvas resolution; fill small holes, drop specks.
2. Skeletonise (:func:`skimage.morphology.skeletonize`) and turn the skeleton
   pixels into a graph: end points and junctions are nodes, the pixel chains
   between them are branches.
3. Prune short spurs (boundary noise), contract branches shorter than the
   merge distance, split loops so every edge joins two distinct keypoints.
4. Bring the count into ``[min_keypoints, max_keypoints]``: split long
   branches at their middle (elbows, knees), contract the shortest branch
   while there are too many; a skeleton too small to split (a disc) gets
   extra interior points by farthest-point sampling.

Every keypoint is a skeleton pixel, so it lies inside the silhouette; it is
then snapped to the nearest covered texture pixel if the finer texture
disagrees. Every connected component of the silhouette (at least
``min_component_fraction`` of the drawn area) gets keypoints, and edges follow
skeleton branches, so the keypoints of each component are connected.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from skimage.morphology import skeletonize
from skimage.transform import resize

from flexiclip.errors import InputError, MeshError
from flexiclip.rig.rig import Rig
from flexiclip.rig.validate import validate_rig

_N8 = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


@dataclass
class AutoRigConfig:
    """Settings of :func:`auto_rig` (lengths are fractions of the canvas size).

    Attributes
    ----------
    alpha_threshold : float
        Coverage above which a pixel belongs to the silhouette (0.5).
    max_grid : int
        Largest working grid side in pixels; the grid is ``min(size, max_grid)`` (512).
    hole_fraction : float
        Holes smaller than ``(hole_fraction * size)²`` are filled (0.08).
    min_component_fraction : float
        Components with less than this fraction of the drawn area get no
        keypoint of their own; the mesh ties them to the nearest one (0.005).
    spur_length : float
        Spurs (end branches at a junction) shorter than ``spur_length * size``
        or than ``spur_radius_factor`` × the local half-thickness are pruned (0.05).
    spur_radius_factor : float
        See ``spur_length`` (1.5).
    merge_distance : float
        Nodes joined by a branch shorter than ``merge_distance * size`` merge (0.04).
    split_length : float
        Branches longer than ``split_length * size`` are split at their middle
        while there is room under ``max_keypoints`` (0.2).
    min_keypoints, max_keypoints : int
        Range of the keypoint count (5, 16).
    """

    alpha_threshold: float = 0.5
    max_grid: int = 512
    hole_fraction: float = 0.08
    min_component_fraction: float = 0.005
    spur_length: float = 0.05
    spur_radius_factor: float = 1.5
    merge_distance: float = 0.04
    split_length: float = 0.2
    min_keypoints: int = 5
    max_keypoints: int = 16


class _Graph:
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
        self._next += 1
        self.pos[self._next], self.comp[self._next], self.inc[self._next] = p, comp, set()
        if protected:
            self.protected.add(self._next)
        return self._next

    def remove_node(self, n: int) -> None:
        for b in list(self.inc[n]):
            self.remove_branch(b)
        del self.pos[n], self.inc[n]
        self.protected.discard(n)

    def add_branch(self, u: int, v: int, path: list[tuple[int, int]]) -> None:
        self._next += 1
        d = np.diff(np.asarray(path, dtype=np.float64), axis=0)
        self.br[self._next], self.blen[self._next] = (u, v, path), float(np.hypot(d[:, 0], d[:, 1]).sum())
        self.inc[u].add(self._next)
        self.inc[v].add(self._next)

    def remove_branch(self, b: int) -> tuple[int, int, list[tuple[int, int]]]:
        u, v, path = self.br.pop(b)
        del self.blen[b]
        self.inc[u].discard(b)
        self.inc[v].discard(b)
        return u, v, path

    def degree(self, n: int) -> int:
        return sum((self.br[b][0] == n) + (self.br[b][1] == n) for b in self.inc[n])

    def shortest(self) -> int:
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


def auto_rig(alpha: np.ndarray, size: int, config: AutoRigConfig | None = None) -> Rig:
    """A rig for a silhouette, from its medial-axis skeleton.

    Parameters
    ----------
    alpha : np.ndarray
        ``(H, W)`` coverage in [0, 1] at texture resolution (``H = size * supersample``).
    size : int
        Canvas side in pixels; keypoints are returned in canvas pixels.
    config : AutoRigConfig, optional
        Thresholds and keypoint range; defaults as documented there.

    Returns
    -------
    Rig
        ``keypoints`` ``(M, 2)`` canvas pixels, ordered per component (largest
        first) breadth-first from its thickest point, with
        ``min_keypoints <= M <= max_keypoints`` (fewer only when the silhouette
        covers fewer working-grid pixels; only the ``max_keypoints`` largest
        components when there are more), ``edges`` ``(E, 2)`` int64 along the
        skeleton, no layers, ``source="auto"``.

    Raises
    ------
    InputError
        If ``alpha`` is not a finite 2-D array.
    MeshError
        If the silhouette is empty.
    """
    cfg = config or AutoRigConfig()
    if size < 1 or cfg.max_keypoints < 1:
        raise InputError(f"auto rig needs a positive canvas size and max_keypoints, got {size} and {cfg.max_keypoints}")
    a = np.asarray(alpha, dtype=np.float64)
    if a.ndim != 2 or min(a.shape) < 1 or not np.isfinite(a).all():
        raise InputError(f"auto rig needs a finite (H, W) alpha image, got shape {a.shape}")
    mask = _working_mask(a, size, cfg)
    if not mask.any():
        raise MeshError(
            f"the clipart's silhouette is empty (no pixel with alpha > {cfg.alpha_threshold}); nothing to rig"
        )
    g = mask.shape[0]
    lab, _ = ndimage.label(mask, structure=np.ones((3, 3)))
    areas = np.bincount(lab.ravel())[1:]
    by_area = np.argsort(-areas, kind="stable")
    keep = [int(c) + 1 for k, c in enumerate(by_area) if k == 0 or areas[c] >= cfg.min_component_fraction * areas.sum()]
    keep = keep[: max(1, cfg.max_keypoints)]
    edt = ndimage.distance_transform_edt(np.pad(mask, 1))[1:-1, 1:-1]
    skel = skeletonize(mask) & np.isin(lab, keep)
    graph = _trace(skel, lab, edt, keep)
    px = g / size  # grid pixels per canvas pixel
    _prune_spurs(graph, edt, max(cfg.spur_length * g, 1.0), cfg.spur_radius_factor)
    _contract_below(graph, cfg.merge_distance * g)
    _split_loops(graph)
    _control_count(graph, cfg, lab, edt, keep, cfg.split_length * g)
    return _to_rig(graph, a, lab, edt, size, px, cfg)


def _working_mask(a: np.ndarray, size: int, cfg: AutoRigConfig) -> np.ndarray:
    """``(g, g)`` bool silhouette on a square grid of side ``g = min(size, max_grid)``."""
    g = int(min(size, cfg.max_grid))
    h, w = a.shape
    if h == w and h % g == 0:
        f = h // g
        small = a.reshape(g, f, g, f).mean(axis=(1, 3))
    else:
        small = resize(a, (g, g), order=1, anti_aliasing=True, preserve_range=True)
    mask = small > cfg.alpha_threshold
    holes, n = ndimage.label(~mask)
    if n:
        border = np.unique(np.concatenate([holes[0], holes[-1], holes[:, 0], holes[:, -1]]))
        hole_area = np.bincount(holes.ravel(), minlength=n + 1)
        small_hole = hole_area < (cfg.hole_fraction * g) ** 2
        small_hole[border] = False
        small_hole[0] = False
        mask |= small_hole[holes]
    return mask


def _trace(skel: np.ndarray, lab: np.ndarray, edt: np.ndarray, keep: list[int]) -> _Graph:
    """Pixel skeleton → graph with end points / junction clusters as nodes."""
    graph = _Graph()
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


def _prune_spurs(graph: _Graph, edt: np.ndarray, min_len: float, radius_factor: float) -> None:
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


def _contract_below(graph: _Graph, min_len: float) -> None:
    """Contract branches shorter than ``min_len``, shortest first."""
    while graph.br:
        b = graph.shortest()
        if graph.blen[b] >= min_len:
            return
        graph.contract(b)
        graph.simplify()


def _split_loops(graph: _Graph) -> None:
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


def _control_count(
    graph: _Graph, cfg: AutoRigConfig, lab: np.ndarray, edt: np.ndarray, keep: list[int], split_len: float
) -> None:
    """Bring the node count into ``[min_keypoints, max_keypoints]`` (see module docstring)."""
    lo, hi = min(cfg.min_keypoints, cfg.max_keypoints), cfg.max_keypoints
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


def _to_rig(
    graph: _Graph, a: np.ndarray, lab: np.ndarray, edt: np.ndarray, size: int, px: float, cfg: AutoRigConfig
) -> Rig:
    """Order nodes (per component, breadth-first from the thickest point), snap to texture, build the Rig."""
    adj: dict[int, set[int]] = {n: set() for n in graph.pos}
    for u, v, _ in graph.br.values():
        if u != v:
            adj[u].add(v)
            adj[v].add(u)
    areas = np.bincount(lab.ravel())
    index: dict[int, int] = {}
    for n0 in sorted(graph.pos, key=lambda n: (-areas[graph.comp[n]], -edt[graph.pos[n]], graph.pos[n])):
        queue = [] if n0 in index else [n0]
        index.setdefault(n0, len(index))
        for n in queue:  # breadth-first: the queue grows while it is read
            for m in sorted(adj[n] - index.keys(), key=graph.pos.__getitem__):
                index[m] = len(index)
                queue.append(m)
    order = sorted(index, key=index.__getitem__)
    grid = np.array([graph.pos[n] for n in order], dtype=np.float64)  # (M, 2) rows, cols
    kp = (grid[:, ::-1] + 0.5) / px
    kp = _snap_inside(kp, a, size, cfg.alpha_threshold)
    edges = sorted({(min(index[u], index[v]), max(index[u], index[v])) for u, v, _ in graph.br.values() if u != v})
    rig = Rig(keypoints=kp, edges=np.asarray(edges, dtype=np.int64).reshape(-1, 2), layers=[], source="auto")
    validate_rig(rig, size, 0)
    return rig


def _snap_inside(kp: np.ndarray, a: np.ndarray, size: int, threshold: float) -> np.ndarray:
    """Move keypoints whose texture pixel is not covered to the nearest covered texture pixel's centre."""
    h, w = a.shape
    sx, sy = w / size, h / size
    cols = np.clip((kp[:, 0] * sx).astype(int), 0, w - 1)
    rows = np.clip((kp[:, 1] * sy).astype(int), 0, h - 1)
    bad = a[rows, cols] <= threshold
    if not bad.any():
        return kp
    _, (ir, ic) = ndimage.distance_transform_edt(a <= threshold, return_indices=True)
    out = kp.copy()
    r, c = ir[rows[bad], cols[bad]], ic[rows[bad], cols[bad]]
    out[bad] = np.stack([(c + 0.5) / sx, (r + 0.5) / sy], axis=1)
    return out
