"""Bind a short stretch of an outline that strays across a cut back to the side it belongs to.

Every anchor and control point is bound to the rest face that contains it
(:func:`~flexiclip.mesh.barycentric_binding.barycentric_binding`). Where a limb is cut free of
the body (:mod:`flexiclip.mesh.cut_contacts`), the seam follows mesh edges, and it can leave a few
faces of one part on the other part's side: the trousers' edge next to a hanging forearm. The
points of the trousers' outline in those faces then go up with the raised arm, while the points
before and after them stay on the hip: a spike of trousers from the hip to the hand in every
vector frame (the raster frames of training, textured from the rest mesh, show only a fleck).

:func:`rebind_across_cuts` walks each subpath. Two consecutive points *jump* when the mesh path
between their faces is much longer than the straight line between the points (it goes round a
cut). A short stretch of points between two jumps, whose neighbours before and after it lie on one
side of the mesh, is bound instead to the nearest faces of that side, with barycentric
coordinates that extend past a face's edge. At rest every point stays exactly where it is; moved,
the stretch follows the outline it is part of.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra

from flexiclip.mesh.barycentric_binding import _barycentrics
from flexiclip.svg.shape import COMMAND_POINTS, SvgShape

#: A mesh path longer than this many times the straight distance, plus :data:`DETOUR_SLACK`
#: pixels, goes round a cut.
DETOUR = 3.0
DETOUR_SLACK = 4.0
#: The longest stretch moved: its points at most this fraction of the canvas side from its
#: neighbours, and at most this fraction of its subpath's points.
MAX_EXTENT = 0.06
MAX_SHARE = 0.25
#: Nearest faces (by centroid) tried for each moved point, and the farthest (a fraction of the
#: canvas side) a point may lie outside the face that carries it.
NEIGHBOURS = 12
MAX_OUTSIDE = 0.02


def _subpaths(shape: SvgShape) -> list[tuple[int, int, bool]]:
    """``(start, end, closed)`` point ranges of the shape's subpaths."""
    out: list[tuple[int, int, bool]] = []
    i, start, closed = 0, -1, False
    for c in shape.commands:
        if c == "M":
            if start >= 0:
                out.append((start, i, closed))
            start, closed = i, False
        elif c == "Z":
            closed = True
        i += COMMAND_POINTS[c]
    if start >= 0:
        out.append((start, i, closed))
    return out


class _Mesh:
    """The rest mesh's vertex graph and face rings, for the side tests."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        self.vertices, self.faces = vertices, faces
        e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
        length = np.linalg.norm(vertices[e[:, 0]] - vertices[e[:, 1]], axis=1)
        self.graph = coo_matrix((length, (e[:, 0], e[:, 1])), shape=(len(vertices),) * 2).tocsr()
        incidence = csr_matrix((np.ones(faces.size), (np.repeat(np.arange(len(faces)), 3), faces.ravel())),
                               shape=(len(faces), len(vertices)))
        ring1 = (incidence @ incidence.T).astype(bool).astype(np.float64)
        self.ring2 = (ring1 @ ring1).tocsr()
        self.centroids = vertices[faces].mean(1)
        key = np.sort(e, axis=1)
        unique, counts = np.unique(key, axis=0, return_counts=True)
        self.boundary = vertices[unique[counts == 1]]  # (B, 2, 2): the outline and both sides of every cut

    def crosses(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """``(S,)`` whether each segment ``p → q`` (``(S, 2)`` each) crosses a boundary edge of the mesh.

        A segment that crosses none lies in the mesh, so its ends' faces are joined by a path
        as long as it: only the others need a search.
        """
        if len(p) == 0 or len(self.boundary) == 0:
            return np.zeros(len(p), dtype=bool)
        a, b = self.boundary[None, :, 0], self.boundary[None, :, 1]  # (1, B, 2)
        p, q = p[:, None], q[:, None]  # (S, 1, 2)

        def side(u: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
            turn: np.ndarray = ((v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1])
                                - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0]))
            return turn

        hit = ((side(p, q, a) * side(p, q, b) < 0) & (side(a, b, p) * side(a, b, q) < 0))
        crossing: np.ndarray = hit.any(1)
        return crossing

    def reach(self, face: int, limit: float) -> np.ndarray:
        """``(V,)`` mesh path lengths from ``face``'s vertices, ``inf`` past ``limit``."""
        dist: np.ndarray = dijkstra(self.graph, directed=False, indices=self.faces[face], min_only=True, limit=limit)
        return dist

    def same_side(self, f: int, g: int, straight: float) -> bool:
        """Whether faces ``f`` and ``g`` are joined by a mesh path of at most a detour of ``straight``."""
        if f == g or self.ring2[f, g] != 0:
            return True
        return bool(np.isfinite(self.reach(f, DETOUR * straight + DETOUR_SLACK)[self.faces[g]]).any())


def _triangle_distance(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """``(C,)`` distances from point ``p`` ``(2,)`` to triangles ``(C, 3, 2)`` (0 inside)."""
    corners = [tri[:, 0], tri[:, 1], tri[:, 2]]
    sides, signs = [], []
    for u, v in zip(corners, corners[1:] + corners[:1]):
        uv = v - u
        t = np.clip(((p - u) * uv).sum(-1) / np.maximum((uv**2).sum(-1), 1e-24), 0.0, 1.0)
        sides.append(np.linalg.norm(u + t[:, None] * uv - p, axis=-1))
        signs.append(uv[:, 0] * (p[1] - u[:, 1]) - uv[:, 1] * (p[0] - u[:, 0]))
    s = np.stack(signs)
    inside = (s >= 0).all(0) | (s <= 0).all(0)
    distance: np.ndarray = np.where(inside, 0.0, np.min(sides, axis=0))
    return distance


def _bary(point: np.ndarray, tri: np.ndarray) -> np.ndarray | None:
    """``(3,)`` barycentric coordinates of ``point`` in ``tri`` ``(3, 2)``, past its edges too."""
    e1, e2 = tri[1] - tri[0], tri[2] - tri[0]
    det = e1[0] * e2[1] - e1[1] * e2[0]
    if abs(det) < 1e-12:
        return None
    coords: np.ndarray = _barycentrics(point, tri[0], e1, e2, det)
    return coords


def rebind_across_cuts(shapes: Sequence[SvgShape], size: int, vertices: np.ndarray, faces: np.ndarray,
                       face_layer: np.ndarray, point_face: np.ndarray,
                       point_bary: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Bind the short stretches of outline that lie across a cut to their neighbours' side.

    Parameters
    ----------
    shapes : sequence of SvgShape
        The binding holds their points one shape after the other.
    size : int
        Canvas side (pixels).
    vertices, faces, face_layer : np.ndarray
        ``(V, 2)`` rest vertices, ``(F, 3)`` faces, ``(F,)`` their layers.
    point_face, point_bary : np.ndarray
        ``(P,)`` / ``(P, 3)`` the binding.

    Returns
    -------
    point_face, point_bary : np.ndarray
        The binding with those stretches moved (copies; coordinates may leave [0, 1]).
    moved : int
        How many points were moved.
    """
    point_face, point_bary = point_face.copy(), point_bary.copy()
    if len(faces) == 0:
        return point_face, point_bary, 0
    mesh = _Mesh(vertices, faces)
    max_extent, max_outside = MAX_EXTENT * float(size), MAX_OUTSIDE * float(size)
    moved, offset = 0, 0
    for shape in shapes:
        pts = np.asarray(shape.points, dtype=np.float64).reshape(-1, 2)
        for s, e, closed in _subpaths(shape):
            ids = offset + np.arange(s, e)
            moved += _subpath(pts[s:e], ids, closed, mesh, face_layer, max_extent, max_outside, point_face,
                              point_bary)
        offset += len(pts)
    return point_face, point_bary, moved


def _subpath(pts: np.ndarray, ids: np.ndarray, closed: bool, mesh: _Mesh, face_layer: np.ndarray,
             max_extent: float, max_outside: float, point_face: np.ndarray, point_bary: np.ndarray) -> int:
    """Rebind the strays of one subpath (points ``pts``, binding rows ``ids``); returns how many."""
    n = len(pts)
    if n < 3:
        return 0
    pairs = n if closed else n - 1
    f = point_face[ids]
    g = np.roll(f, -1)[:pairs]
    step = np.linalg.norm(np.roll(pts, -1, axis=0)[:pairs] - pts[:pairs], axis=1)
    adjacent = (f[:pairs] == g) | (np.asarray(mesh.ring2[f[:pairs], g]).ravel() != 0)  # most pairs: no search
    # a step longer than the longest stretch cannot bound one; a straight line in the mesh joins its faces
    apart = np.flatnonzero(~adjacent & (step <= max_extent))
    apart = apart[mesh.crosses(pts[apart], pts[(apart + 1) % n])]
    jumps = [int(i) for i in apart if not mesh.same_side(int(f[i]), int(g[i]), float(step[i]))]
    if len(jumps) < 2:
        return 0
    moved = 0
    for a, b in zip(jumps, jumps[1:] + ([jumps[0] + n] if closed else [])):
        stretch = np.arange(a + 1, b + 1) % n  # the points between the jump after a and the jump after b
        before, after = a % n, (b + 1) % n
        if len(stretch) > MAX_SHARE * n or (not closed and b + 1 >= n):
            continue
        ends = pts[[before, after]]
        extent = float(np.linalg.norm(pts[stretch][:, None] - ends[None], axis=-1).max())
        fa, fb = int(point_face[ids[before]]), int(point_face[ids[after]])
        if extent > max_extent or not mesh.same_side(fa, fb, float(np.linalg.norm(ends[1] - ends[0]))):
            continue
        limit = DETOUR * extent + DETOUR_SLACK
        # each face's mesh path from either neighbour (its farthest vertex)
        reach = np.stack([mesh.reach(fa, limit)[mesh.faces].max(-1), mesh.reach(fb, limit)[mesh.faces].max(-1)])
        layer = face_layer == face_layer[fa]
        for i in stretch:
            p = pts[i]
            straight = np.linalg.norm(ends - p, axis=1)[:, None]  # (2, 1) from each neighbour
            side = np.flatnonzero(layer & (reach <= DETOUR * straight + DETOUR_SLACK).any(0))  # no detour
            # ... and not as near its own face's side (faces near the cut's end are both)
            own = mesh.reach(int(point_face[ids[i]]), limit)[mesh.faces[side]].max(-1)
            near = np.linalg.norm(mesh.centroids[side] - p, axis=1)
            keep = ~(own <= DETOUR * near + DETOUR_SLACK)
            side, near = side[keep], near[keep]
            if len(side) == 0:
                continue
            order = side[np.argsort(near)[:NEIGHBOURS]]
            gap = _triangle_distance(p, mesh.vertices[mesh.faces[order]])
            best = int(order[np.argmin(gap)])
            bary = _bary(p, mesh.vertices[mesh.faces[best]])
            if gap.min() > max_outside or bary is None:
                continue  # no face of that side near enough to carry it
            point_face[ids[i]], point_bary[ids[i]] = best, bary
            moved += 1
    return moved
