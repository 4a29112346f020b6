"""cut_contacts: parts that only touch come apart, joined parts stay joined, nothing else changes."""

from __future__ import annotations

import numpy as np
import torch

from flexiclip.deform.arap import ARAPDeformer
from flexiclip.mesh.build_mesh import MeshConfig, build_mesh
from flexiclip.mesh.cut_contacts import bone_blocks, cut_contacts
from flexiclip.rig.rig import Rig
from tests._support.cliparts import EXAMPLES


def _grid(w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    """A ``w × h`` grid of unit squares, two triangles each (counter-clockwise on screen)."""
    xs, ys = np.meshgrid(np.arange(w + 1, dtype=np.float64), np.arange(h + 1, dtype=np.float64))
    verts = np.stack([xs.ravel(), ys.ravel()], 1)
    idx = np.arange((w + 1) * (h + 1)).reshape(h + 1, w + 1)
    faces = []
    for r in range(h):
        for c in range(w):
            a, b, d, e = idx[r, c], idx[r, c + 1], idx[r + 1, c], idx[r + 1, c + 1]
            faces += [(a, d, b), (b, d, e)]
    return verts, np.asarray(faces, dtype=np.int64)


def _legs() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Two legs pressed together: a 4 × 8 block, hips on top joined by a bar, knees, ankles."""
    verts, faces = _grid(4, 8)
    kp = np.array([[1.0, 0.0], [3.0, 0.0], [1.0, 4.0], [3.0, 4.0], [1.0, 8.0], [3.0, 8.0]])
    edges = np.array([[0, 1], [0, 2], [2, 4], [1, 3], [3, 5]])  # hips 0, 1; knees 2, 3; ankles 4, 5
    return verts, faces, kp, edges


def _shared_edges(faces: np.ndarray, a: np.ndarray, b: np.ndarray) -> int:
    ea = {tuple(sorted(e)) for f in faces[a] for e in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))}
    eb = {tuple(sorted(e)) for f in faces[b] for e in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))}
    return len(ea & eb)


def test_blocks_group_cycles_and_keep_bridges_apart() -> None:
    coco = np.array([(0, 1), (0, 2), (1, 2), (1, 3), (3, 5), (2, 4), (4, 6), (1, 7), (2, 8), (7, 8),
                     (7, 9), (9, 11), (8, 10), (10, 12)])
    block = bone_blocks(coco, 13)
    torso = [0, 1, 2, 7, 8, 9]  # head triangle and torso quad: one rigid body
    assert len(set(block[torso])) == 1
    assert len(set(block)) == 1 + 8  # plus the eight limb bones


def test_shins_pressed_together_are_cut_apart_but_the_thighs_stay_one_piece() -> None:
    verts, faces, kp, edges = _legs()
    new_v, new_f, origin = cut_contacts(verts, faces, kp, edges)
    np.testing.assert_array_equal(new_v[: len(verts)], verts)
    np.testing.assert_allclose(new_v, verts[origin])  # duplicates sit where their originals are
    centre = verts[faces].mean(1)
    left = np.flatnonzero((centre[:, 0] < 2) & (centre[:, 1] > 5))  # the shins, four joints apart
    right = np.flatnonzero((centre[:, 0] > 2) & (centre[:, 1] > 5))
    assert _shared_edges(faces, left, right) > 0 and _shared_edges(new_f, left, right) == 0
    low_l, low_r = left[centre[left, 1] > 6], right[centre[right, 1] > 6]
    assert len(set(new_f[low_l].ravel()) & set(new_f[low_r].ravel())) == 0  # not even a corner
    thigh_l = np.flatnonzero((centre[:, 0] < 2) & (centre[:, 1] > 1) & (centre[:, 1] < 3))
    thigh_r = np.flatnonzero((centre[:, 0] > 2) & (centre[:, 1] > 1) & (centre[:, 1] < 3))
    assert _shared_edges(new_f, thigh_l, thigh_r) > 0  # two hops apart, at the hips: one piece


def test_cut_legs_move_independently() -> None:
    verts, faces, kp, edges = _legs()
    rig = Rig(kp, edges)
    from flexiclip.mesh.mesh import Mesh

    def mesh_of(v: np.ndarray, f: np.ndarray) -> Mesh:
        ids = np.array([int(np.argmin(np.linalg.norm(v - k, axis=1))) for k in kp])
        return Mesh(v, f, ids, ids, np.arange(len(kp)), np.zeros((len(kp), 2)), np.zeros(len(f), np.int64))

    moved = kp.copy()
    moved[4] += [-3.0, -1.0]  # the left foot steps out; the right stays
    stays = np.flatnonzero((verts[:, 0] >= 3) & (verts[:, 1] >= 6))  # the right shin's lower end
    uncut = ARAPDeformer(mesh_of(verts, faces))(torch.as_tensor(moved[None]))[0].numpy()
    new_v, new_f, _ = cut_contacts(verts, faces, kp, rig.edges)
    cut = ARAPDeformer(mesh_of(new_v, new_f))(torch.as_tensor(moved[None]))[0].numpy()
    drag_uncut = np.linalg.norm(uncut[stays] - verts[stays], axis=1).max()
    drag_cut = np.linalg.norm(cut[stays] - verts[stays], axis=1).max()
    assert drag_cut < 0.5 * drag_uncut and drag_cut < 0.3, (drag_cut, drag_uncut)


def test_build_mesh_cuts_only_touching_parts_and_keeps_the_rest_render() -> None:
    from flexiclip.clipart.load import load

    clip = load(EXAMPLES / "pip.svg", size=128)
    plain = build_mesh(clip, MeshConfig(cut_contacts=False))
    cut = build_mesh(clip)
    assert cut.num_faces == plain.num_faces
    np.testing.assert_allclose(cut.vertices[cut.faces], plain.vertices[plain.faces])  # same triangles
    np.testing.assert_allclose(cut.vertices[cut.keypoint_ids], clip.rig.keypoints, atol=1e-9)


def _arm_against_torso() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A torso quad (columns 0-4, a cycle: the body) with an arm hanging against its right side
    (columns 4-6), shoulder at the top right corner, elbow and wrist below it."""
    verts, faces = _grid(6, 12)
    kp = np.array([[1.0, 1.0], [3.1, 1.0], [1.0, 11.0], [3.1, 11.0],  # torso corners
                   [5.0, 6.0], [5.0, 11.0]])  # elbow, wrist of the arm hanging from kp 1
    edges = np.array([[0, 1], [1, 3], [3, 2], [2, 0], [1, 4], [4, 5]])
    return verts, faces, kp, edges


def test_an_arm_against_the_body_is_cut_below_the_shoulder_and_joined_at_it() -> None:
    verts, faces, kp, edges = _arm_against_torso()
    new_v, new_f, origin = cut_contacts(verts, faces, kp, edges)
    np.testing.assert_allclose(new_v, verts[origin])
    centre = verts[faces].mean(1)
    arm = np.flatnonzero((centre[:, 0] > 4.0) & (centre[:, 1] > 6.0))
    body = np.flatnonzero((centre[:, 0] < 4.0) & (centre[:, 0] > 3.0) & (centre[:, 1] > 6.0))
    assert _shared_edges(faces, arm, body) > 0
    assert _shared_edges(new_f, arm, body) == 0  # the forearm only lies against the flank
    top_arm = np.flatnonzero((centre[:, 0] > 4.0) & (centre[:, 1] < 2.0))
    top_body = np.flatnonzero((centre[:, 0] < 4.0) & (centre[:, 0] > 3.0) & (centre[:, 1] < 2.0))
    assert _shared_edges(new_f, top_arm, top_body) > 0  # at the shoulder: one piece


def test_a_tree_skeleton_keeps_its_body_whole_beside_the_limbs() -> None:
    """Without a cycle (an automatic rig's tree) the body rule does not apply: nothing is cut
    between an arm and the trunk it hangs beside."""
    verts, faces = _grid(6, 12)
    kp = np.array([[2.0, 1.0], [2.0, 11.0], [3.1, 1.0], [5.0, 6.0], [5.0, 11.0], [0.5, 3.0]])
    edges = np.array([[0, 1], [0, 2], [2, 3], [3, 4], [0, 5]])  # spine, collarbone, upper arm, forearm, an arm
    new_v, new_f, _ = cut_contacts(verts, faces, kp, edges)
    assert len(new_v) == len(verts)
    np.testing.assert_array_equal(new_f, faces)


def test_a_straight_arm_keeps_its_elbow_whole() -> None:
    verts, faces, kp, edges = _arm_against_torso()
    _, new_f, _ = cut_contacts(verts, faces, kp, edges)
    centre = verts[faces].mean(1)
    upper = np.flatnonzero((centre[:, 0] > 4.0) & (centre[:, 1] > 4.0) & (centre[:, 1] < 6.0))
    fore = np.flatnonzero((centre[:, 0] > 4.0) & (centre[:, 1] > 6.0) & (centre[:, 1] < 8.0))
    assert _shared_edges(new_f, upper, fore) > 0  # the bones point away from each other: no fold


def _folded_arm() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A torso quad (columns 0-4) and an arm folded on itself beside it: the upper arm hangs
    from the shoulder (kp 1) down to the elbow at the bottom, the forearm goes back up to
    the wrist near the top, lying against the upper arm."""
    verts, faces = _grid(8, 12)
    kp = np.array([[1.0, 1.0], [3.1, 1.0], [1.0, 11.0], [3.1, 11.0],  # torso corners
                   [5.0, 11.5], [6.8, 2.0]])  # elbow, wrist
    edges = np.array([[0, 1], [1, 3], [3, 2], [2, 0], [1, 4], [4, 5]])
    return verts, faces, kp, edges


def test_a_folded_arm_is_cut_along_its_fold_and_joined_at_the_elbow() -> None:
    verts, faces, kp, edges = _folded_arm()
    new_v, new_f, origin = cut_contacts(verts, faces, kp, edges)
    np.testing.assert_allclose(new_v, verts[origin])
    centre = verts[faces].mean(1)
    def off_line(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        u, w = b - a, centre - a
        return np.abs(u[0] * w[:, 1] - u[1] * w[:, 0]) / np.linalg.norm(u)

    d_upper, d_fore = off_line(kp[1], kp[4]), off_line(kp[4], kp[5])
    arm = (centre[:, 0] > 4.0)
    upper = np.flatnonzero(arm & (d_upper < d_fore) & (centre[:, 1] > 3.0) & (centre[:, 1] < 8.0))
    fore = np.flatnonzero(arm & (d_fore < d_upper) & (centre[:, 1] > 3.0) & (centre[:, 1] < 8.0))
    assert _shared_edges(faces, upper, fore) > 0
    assert _shared_edges(new_f, upper, fore) == 0  # along the fold they only touch
    near_u = np.flatnonzero(arm & (d_upper < d_fore) & (centre[:, 1] > 10.5))
    near_f = np.flatnonzero(arm & (d_fore < d_upper) & (centre[:, 1] > 10.5))
    assert _shared_edges(new_f, near_u, near_f) > 0  # at the elbow: one piece


def _fans(faces: np.ndarray, v: int) -> int:
    """The number of fans at vertex ``v``: its faces joined across the edges they share through it."""
    ring = [set(f.tolist()) - {v} for f in faces if v in f]
    label = list(range(len(ring)))

    def root(i: int) -> int:
        while label[i] != i:
            i = label[i]
        return i

    for i in range(len(ring)):
        for j in range(i):
            if ring[i] & ring[j]:
                label[root(i)] = root(j)
    return len({root(i) for i in range(len(ring))})


def test_split_fans_leaves_every_vertex_one_fan_and_the_largest_its_vertex() -> None:
    """Random triangulations with a third of their faces taken out (many bow ties): afterwards every
    vertex has exactly one fan, the faces are the same triangles (copies sit where their originals
    were, and carry their origin), and each split vertex kept its largest fan."""
    from scipy.spatial import Delaunay

    from flexiclip.mesh.cut_contacts import _split_fans

    split_total = 0
    for seed in range(6):
        rng = np.random.default_rng(seed)
        pts = rng.random((80, 2))
        tri = Delaunay(pts).simplices
        faces = tri[rng.random(len(tri)) > 0.35]
        origin = np.arange(80) + 1000
        new_v, new_f, new_o = _split_fans(pts, faces, origin)
        split_total += len(new_v) - len(pts)
        assert new_f.shape == faces.shape
        np.testing.assert_array_equal(new_v[new_f], pts[faces])  # the same triangles, corner by corner
        np.testing.assert_array_equal(new_o[len(pts):], origin[[np.flatnonzero((new_v[len(pts):][i] == pts).all(1))[0]
                                                                for i in range(len(new_v) - len(pts))]])
        for v in np.unique(new_f):
            assert _fans(new_f, int(v)) == 1
        for v in range(len(pts)):  # the original vertex keeps a fan at least as large as each copy's
            copies = [c for c in range(len(pts), len(new_v)) if (new_v[c] == pts[v]).all()]
            if copies:
                kept = int((new_f == v).any(axis=1).sum())
                assert all(kept >= int((new_f == c).any(axis=1).sum()) for c in copies)
    assert split_total > 20  # the cases do have bow ties
