"""Cut a mesh apart where two body parts only touch (legs pressed together, a hand on a hip)."""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

__all__ = ["BODY_REACH", "FOLD_REACH", "MIN_HOPS", "SURFACE_SLACK", "bone_blocks", "cut_contacts", "face_components",
           "segment_distance"]

#: Parts this many joints apart or more only touch where they meet (a foot on the other
#: shin, two shins): two hops (an upper arm and the spine, both at the collarbone; two
#: thighs, both at the pelvis) are one piece of the drawing, which a cut would tear.
MIN_HOPS = 3
#: A limb also only touches the body it hangs from (an arm against the flank, a hand on
#: the hip) farther than this many lengths of its first bone from where it joins it; nearer,
#: the two are the one piece of the drawing around the joint (a shoulder, a hip).
BODY_REACH = 0.5
#: ... and only where the limb's own surface is: within this many of its half-widths of
#: its bones (beyond, the faces nearest the limb's bones are the body's own flesh).
SURFACE_SLACK = 2.0
#: Two neighbouring limb bones (an upper arm and its forearm) only touch where the limb
#: folds back on itself: where a vertex lies along both bones, farther from the joint they
#: share than this fraction of each bone's length (a straight or right-angled joint never
#: has such a vertex: its bones point away from each other, or its crease is a half-width long).
FOLD_REACH = 0.3


def bone_blocks(edges: np.ndarray, num_keypoints: int) -> np.ndarray:
    """The block of each skeleton edge: edges on cycles that meet are one block.

    Edges on a cycle of the skeleton (a head–shoulders triangle, a torso quad)
    are one rigid body; cycle edges that share a keypoint join the same block.
    Every other edge (a bridge: removing it splits the skeleton) is a block of its own.

    Parameters
    ----------
    edges : np.ndarray
        ``(E, 2)`` int keypoint pairs.
    num_keypoints : int
        ``M``.

    Returns
    -------
    np.ndarray
        ``(E,)`` int64 block label per edge.
    """
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    on_cycle = np.zeros(len(edges), dtype=bool)
    for e in range(len(edges)):  # e lies on a cycle iff its ends stay joined without it
        rest = np.delete(edges, e, axis=0)
        adj = coo_matrix((np.ones(len(rest)), (rest[:, 0], rest[:, 1])), shape=(num_keypoints, num_keypoints))
        _, label = connected_components(adj, directed=False)
        on_cycle[e] = label[edges[e, 0]] == label[edges[e, 1]]
    block = np.arange(len(edges), dtype=np.int64)
    cyc = edges[on_cycle]
    if len(cyc):  # cycle edges joined through shared keypoints
        adj = coo_matrix((np.ones(len(cyc)), (cyc[:, 0], cyc[:, 1])), shape=(num_keypoints, num_keypoints))
        _, label = connected_components(adj, directed=False)
        block[on_cycle] = len(edges) + label[cyc[:, 0]]
    return block


def segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(P, S)`` distances from points ``(P, 2)`` to segments ``a → b`` (``(S, 2)`` each)."""
    ab = b - a
    length2 = np.maximum((ab**2).sum(-1), 1e-12)
    t = np.clip(((points[:, None, :] - a[None]) * ab[None]).sum(-1) / length2[None], 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    dist: np.ndarray = np.linalg.norm(points[:, None, :] - nearest, axis=-1)
    return dist


def cut_contacts(vertices: np.ndarray, faces: np.ndarray, keypoints: np.ndarray, edges: np.ndarray,
                 keep: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split the mesh along edges where two parts with no joint between them meet.

    Each face belongs to the skeleton bone nearest its centroid, and each bone to its
    block (:func:`bone_blocks`). Two limb blocks at least :data:`MIN_HOPS` joints apart
    (two shins, a foot and the other knee, two hands) only touch where their faces meet.
    Nearer ones (an upper arm and the torso), and any block at a junction of the skeleton
    (the torso, a pelvis, a collarbone: the body the limbs hang from), are one piece of
    the drawing: a cut there would tear it where a limb's faces reach into the body. Every mesh edge between faces of
    two blocks that only touch is cut: its vertices are duplicated so that the faces on
    either side no longer share them. Vertices in ``keep`` (keypoint
    vertices) stay with the faces of the bones that end at them.

    Parameters
    ----------
    vertices, faces : np.ndarray
        ``(V, 2)`` rest positions and ``(F, 3)`` int vertex indices.
    keypoints : np.ndarray
        ``(M, 2)`` keypoint positions.
    edges : np.ndarray
        ``(E, 2)`` skeleton edges (``E = 0``: nothing is cut).
    keep : np.ndarray, optional
        ``(K,)`` vertex ids that must keep their index (they stay in the faces of
        the bones incident to them where possible).

    Returns
    -------
    vertices : np.ndarray
        ``(V', 2)``, the first ``V`` unchanged, duplicates appended.
    faces : np.ndarray
        ``(F, 3)`` with cut edges re-indexed.
    origin : np.ndarray
        ``(V',)`` int64, the original vertex of each vertex.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    origin = np.arange(len(vertices), dtype=np.int64)
    if len(edges) < 2 or len(faces) == 0:
        return vertices, faces, origin
    keypoints = np.asarray(keypoints, dtype=np.float64)
    blocks = bone_blocks(edges, len(keypoints))
    block_ids = np.unique(blocks)
    members = [set(edges[blocks == b].ravel().tolist()) for b in block_ids]
    joined = np.array([[bool(a & b) for b in members] for a in members])  # blocks sharing a keypoint
    degree = np.bincount(edges.ravel(), minlength=len(keypoints))
    central = np.array([any(degree[k] >= 3 for k in m) for m in members])  # at a junction: the body
    body = block_ids >= len(edges)  # the cycle blocks (a torso quad, a head triangle) when there are any
    hub = body if body.any() else central  # what the limbs hang from
    touch = (_block_hops(joined) >= MIN_HOPS) & ~hub[:, None] & ~hub[None, :]
    attach, reach = _attachments(edges, len(keypoints), keypoints, blocks, block_ids, body)
    half_width = _half_widths(vertices, faces, keypoints, edges, blocks, block_ids, attach, reach)
    centroid = vertices[faces].mean(axis=1)
    nearest = segment_distance(centroid, keypoints[edges[:, 0]], keypoints[edges[:, 1]]).argmin(axis=1)
    face_block = np.searchsorted(block_ids, blocks[nearest])
    # group the faces around each vertex: faces stay together unless their blocks only touch
    corner_v = faces.ravel()
    corner_f = np.repeat(np.arange(len(faces)), 3)
    new_vertices = [vertices]
    new_origin = [origin]
    out = faces.copy()
    count = len(vertices)
    order = np.argsort(corner_v, kind="stable")
    starts = np.flatnonzero(np.r_[True, np.diff(corner_v[order]) != 0])
    ends = np.r_[starts[1:], len(order)]
    keep_set = set() if keep is None else {int(k) for k in np.asarray(keep).ravel()}
    for s, e in zip(starts, ends):
        v = int(corner_v[order[s]])
        ring = corner_f[order[s:e]]
        ring_blocks = np.unique(face_block[ring])
        if len(ring_blocks) < 2:
            continue
        here = _touch_at(vertices[v], ring_blocks, touch, hub, joined, attach, reach, keypoints, edges, blocks,
                         block_ids, half_width)
        if not here[np.ix_(ring_blocks, ring_blocks)].any():
            continue
        groups = _block_groups(ring_blocks, here)
        if len(groups) < 2:
            continue
        first = _kept_group(groups, v, keypoints, vertices, edges, blocks, block_ids) if v in keep_set else 0
        for gi, group in enumerate(groups):
            if gi == first:
                continue
            sel = ring[np.isin(face_block[ring], group)]
            new_vertices.append(vertices[v][None])
            new_origin.append(np.array([v]))
            for f in sel:
                out[f][out[f] == v] = count
            count += 1
    vertices, origin = np.concatenate(new_vertices), np.concatenate(new_origin)
    return _split_fans(vertices, out, origin)


def _attachments(edges: np.ndarray, num_keypoints: int, keypoints: np.ndarray, blocks: np.ndarray,
                 block_ids: np.ndarray, central: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where each limb block joins the body, and how far from there it only touches it.

    Returns ``attach`` ``(B,)`` (the body keypoint nearest the block along the skeleton,
    ``-1`` for body blocks and limbs not joined to one) and ``reach`` ``(B,)``
    (:data:`BODY_REACH` times the length of the block chain's first bone from there).
    """
    n_b = len(block_ids)
    attach = np.full(n_b, -1, dtype=np.int64)
    reach = np.zeros(n_b)
    body = set(edges[np.isin(blocks, block_ids[central])].ravel().tolist())
    if not body:
        return attach, reach
    adj: list[list[int]] = [[] for _ in range(num_keypoints)]
    for a, b in edges:
        adj[int(a)].append(int(b))
        adj[int(b)].append(int(a))
    for bi in np.flatnonzero(~central):
        start = set(edges[blocks == block_ids[bi]].ravel().tolist())
        prev = {k: -1 for k in start}  # BFS from the block towards the body
        frontier = sorted(start)
        found = next((k for k in frontier if k in body), -1)
        while found < 0 and frontier:
            nxt = []
            for k in frontier:
                for j in adj[k]:
                    if j not in prev:
                        prev[j] = k
                        nxt.append(j)
            frontier = nxt
            found = next((k for k in frontier if k in body), -1)
        if found < 0:
            continue
        first = prev[found] if prev[found] >= 0 else next((j for j in adj[found] if j in start), -1)
        if first < 0:
            continue
        attach[bi] = found
        reach[bi] = BODY_REACH * float(np.linalg.norm(keypoints[first] - keypoints[found]))
    return attach, reach


def _half_widths(vertices: np.ndarray, faces: np.ndarray, keypoints: np.ndarray, edges: np.ndarray,
                 blocks: np.ndarray, block_ids: np.ndarray, attach: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """``(B,)`` each limb's half-width: the median distance from its bones beyond its reach
    to the mesh outline (``inf`` where unknown)."""
    out = np.full(len(block_ids), np.inf)
    if not (attach >= 0).any():
        return out
    pairs = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    uniq, count = np.unique(pairs, axis=0, return_counts=True)
    outline = vertices[np.unique(uniq[count == 1])]
    if not len(outline):
        return out
    t = np.linspace(0.0, 1.0, 9)
    for b in np.flatnonzero(attach >= 0):
        bone = edges[blocks == block_ids[b]]
        pts = (keypoints[bone[:, 0]][:, None] * (1 - t)[None, :, None]
               + keypoints[bone[:, 1]][:, None] * t[None, :, None]).reshape(-1, 2)
        pts = pts[np.linalg.norm(pts - keypoints[attach[b]], axis=1) > reach[b]]
        if len(pts):
            out[b] = float(np.median(np.linalg.norm(pts[:, None] - outline[None], axis=-1).min(axis=1)))
    return out


def _touch_at(point: np.ndarray, ring_blocks: np.ndarray, touch: np.ndarray, hub: np.ndarray,
              joined: np.ndarray, attach: np.ndarray, reach: np.ndarray, keypoints: np.ndarray,
              edges: np.ndarray, blocks: np.ndarray, block_ids: np.ndarray, half_width: np.ndarray) -> np.ndarray:
    """``touch`` at one vertex, where limbs also only touch what they lie against.

    A limb is *loose* here when the vertex is beyond its reach from where it joins the
    body and on its own surface (within :data:`SURFACE_SLACK` half-widths of its bones).
    A loose limb only touches the body (an arm against the flank) and any other limb it
    shares no keypoint with (a forearm against a thigh); its own neighbours on the chain
    stay joined, except where the limb folds back on itself (:func:`_folds`).
    """
    loose = []
    for b in ring_blocks:
        if attach[b] < 0 or np.linalg.norm(point - keypoints[attach[b]]) <= reach[b]:
            continue
        bone = edges[blocks == block_ids[b]]
        d = segment_distance(point[None], keypoints[bone[:, 0]], keypoints[bone[:, 1]]).min()
        if d <= SURFACE_SLACK * half_width[b]:
            loose.append(int(b))
    here: np.ndarray = touch.copy()
    for a, b in _folds(point, ring_blocks, hub, joined, attach, keypoints, edges, blocks, block_ids, half_width):
        here[a, b] = here[b, a] = True
    for a in loose:
        for b in ring_blocks:
            if b != a and (hub[b] or not joined[a, b]):
                here[a, b] = here[b, a] = True
    return here


def _folds(point: np.ndarray, ring_blocks: np.ndarray, hub: np.ndarray, joined: np.ndarray, attach: np.ndarray,
           keypoints: np.ndarray, edges: np.ndarray, blocks: np.ndarray, block_ids: np.ndarray,
           half_width: np.ndarray) -> list[tuple[int, int]]:
    """Neighbouring limb blocks that only touch at ``point``: a folded limb's two bones.

    The vertex lies on both bones' surfaces (within :data:`SURFACE_SLACK` half-widths)
    and along both, beyond :data:`FOLD_REACH` of their lengths from their shared joint
    (a forearm folded against its upper arm, a shin against its thigh in a crouch).
    """
    out = []
    limbs = [int(b) for b in ring_blocks if not hub[b] and attach[b] >= 0]
    for i, a in enumerate(limbs):
        for b in limbs[i + 1:]:
            if not joined[a, b]:
                continue
            bone_a, bone_b = edges[blocks == block_ids[a]], edges[blocks == block_ids[b]]
            if len(bone_a) != 1 or len(bone_b) != 1:
                continue
            shared = set(bone_a[0].tolist()) & set(bone_b[0].tolist())
            if len(shared) != 1:
                continue
            k = shared.pop()
            folded = True
            for bone, blk in ((bone_a[0], a), (bone_b[0], b)):
                far = keypoints[bone[1] if bone[0] == k else bone[0]]
                axis = far - keypoints[k]
                length = float(np.linalg.norm(axis))
                along = float((point - keypoints[k]) @ axis) / max(length, 1e-12)
                near = segment_distance(point[None], keypoints[k][None], far[None])[0, 0]
                if along <= FOLD_REACH * length or near > SURFACE_SLACK * half_width[blk]:
                    folded = False
                    break
            if folded:
                out.append((a, b))
    return out


def _split_fans(vertices: np.ndarray, faces: np.ndarray,
                origin: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Give every vertex one fan: where a cut left faces meeting at a single vertex (a
    bow tie), each further fan gets its own copy, so no part hangs on by a point.

    A vertex's fans are the components of its faces joined across the edges they share
    through it: one graph over every face corner, whose components are all the fans at once.
    The vertex stays with its largest fan (the one with the lowest face among equals); each
    other fan, in the order of its lowest face, gets a copy appended, vertex by vertex.
    """
    faces = faces.copy()
    num_faces = len(faces)
    if num_faces == 0:
        return vertices, faces, origin
    corner = np.arange(3 * num_faces).reshape(num_faces, 3)  # node of (face, corner slot)
    # each face's three edges, as (smaller, larger) vertex, with the nodes of both ends' corners
    slots = np.array([[0, 1], [1, 2], [2, 0]])
    ends = faces[:, slots].reshape(-1, 2)
    nodes = corner[:, slots].reshape(-1, 2)
    swap = ends[:, 0] > ends[:, 1]
    ends[swap], nodes[swap] = ends[swap][:, ::-1], nodes[swap][:, ::-1]
    order = np.lexsort((ends[:, 1], ends[:, 0]))
    ends, nodes = ends[order], nodes[order]
    same = np.flatnonzero((ends[1:] == ends[:-1]).all(axis=1))  # consecutive faces sharing an edge
    # two faces sharing edge (u, w) join their corners at u, and at w
    rows = np.concatenate([nodes[same, 0], nodes[same, 1]])
    cols = np.concatenate([nodes[same + 1, 0], nodes[same + 1, 1]])
    graph = coo_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(3 * num_faces,) * 2)
    _, fan = connected_components(graph, directed=False)
    corner_v, corner_f = faces.ravel(), np.repeat(np.arange(num_faces), 3)
    # per vertex, the number of distinct fans; only vertices with two or more need work
    pairs = np.unique(np.stack([corner_v, fan], axis=1), axis=0)
    split = np.flatnonzero(np.bincount(pairs[:, 0], minlength=len(vertices)) > 1)
    if not len(split):
        return vertices, faces, origin
    extra_v: list[np.ndarray] = []
    extra_o: list[int] = []
    count = len(vertices)
    at = np.isin(corner_v, split)
    by_vertex = np.argsort(corner_v[at], kind="stable")  # each vertex's corners in face order
    cv, cf, cfan = corner_v[at][by_vertex], corner_f[at][by_vertex], fan[at][by_vertex]
    starts = np.flatnonzero(np.r_[True, cv[1:] != cv[:-1]])
    for s, e in zip(starts, np.r_[starts[1:], len(cv)]):
        v, ring, labels = int(cv[s]), cf[s:e], cfan[s:e]
        kinds, first, sizes = np.unique(labels, return_index=True, return_counts=True)
        by_first = np.argsort(first)  # fans in the order of their lowest face
        kinds, sizes = kinds[by_first], sizes[by_first]
        biggest = int(np.argmax(sizes))
        for k in range(len(kinds)):
            if k == biggest:
                continue
            for f in ring[labels == kinds[k]]:
                faces[f][faces[f] == v] = count
            extra_v.append(vertices[v])
            extra_o.append(int(origin[v]))
            count += 1
    return np.concatenate([vertices, np.stack(extra_v)]), faces, np.concatenate([origin, np.asarray(extra_o)])


def _block_hops(joined: np.ndarray) -> np.ndarray:
    """``(B, B)`` hops between blocks, two blocks one hop apart when they share a keypoint."""
    n = len(joined)
    hops = np.full((n, n), n + 1, dtype=np.int64)
    for start in range(n):
        hops[start, start] = 0
        frontier, d = [start], 0
        while frontier:
            d += 1
            nxt = [int(j) for i in frontier for j in np.flatnonzero(joined[i]) if hops[start, j] > d]
            for j in nxt:
                hops[start, j] = d
            frontier = list(dict.fromkeys(nxt))
    return hops


def _block_groups(ring_blocks: np.ndarray, touch: np.ndarray) -> list[list[int]]:
    """Blocks around one vertex joined where they share a keypoint (transitively)."""
    n = len(ring_blocks)
    joined = ~touch[np.ix_(ring_blocks, ring_blocks)]
    _, label = connected_components(coo_matrix(joined.astype(np.int8)), directed=False)
    return [ring_blocks[label == k].tolist() for k in range(int(label.max()) + 1)] if n else []


def _kept_group(groups: list[list[int]], v: int, keypoints: np.ndarray, vertices: np.ndarray, edges: np.ndarray,
                blocks: np.ndarray, block_ids: np.ndarray) -> int:
    """For a keypoint vertex: the group holding a bone that ends at that keypoint."""
    at = np.flatnonzero(np.linalg.norm(keypoints - vertices[v], axis=1) < 1e-9)
    for gi, group in enumerate(groups):
        for b in group:
            ends = edges[blocks == block_ids[b]].ravel()
            if np.isin(at, ends).any():
                return gi
    return 0


def face_components(faces: np.ndarray, num_vertices: int) -> np.ndarray:
    """``(F,)`` connected-component label of each face (faces joined through shared vertices)."""
    f = np.asarray(faces, dtype=np.int64)
    rows = np.repeat(np.arange(len(f)), 3)
    graph = coo_matrix((np.ones(len(rows)), (rows, f.ravel())), shape=(len(f), num_vertices)).tocsr()
    _, label = connected_components(graph @ graph.T, directed=False)
    out: np.ndarray = label.astype(np.int64)
    return out
