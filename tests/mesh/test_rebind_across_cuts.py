"""``rebind_across_cuts``: a short stretch of outline in the faces across a cut follows its own side."""

from __future__ import annotations

import numpy as np
import pytest

from flexiclip.mesh.barycentric_binding import barycentric_binding
from flexiclip.mesh.rebind_across_cuts import rebind_across_cuts
from flexiclip.svg.shape import SvgShape
from tests._support.cliparts import SHARED_CLIPARTS

SIZE = 256


def grid(width: int, height: int, cut_column: int | None) -> tuple[np.ndarray, np.ndarray]:
    """A unit grid of ``width × height`` cells, two triangles each; without the faces of column
    ``cut_column`` below the top row (a body and an arm side by side, joined at the shoulder)."""
    xs, ys = np.meshgrid(np.arange(width + 1, dtype=np.float64), np.arange(height + 1, dtype=np.float64))
    vertices = np.stack([xs.ravel(), ys.ravel()], axis=1)
    faces = []
    for y in range(height):
        for x in range(width):
            if cut_column is not None and x == cut_column and y > 0:
                continue  # the gap between body and arm (y = 0 is the top row)
            row, below = y * (width + 1), (y + 1) * (width + 1)
            a, b, c, d = row + x, row + x + 1, below + x, below + x + 1
            faces += [(a, b, d), (a, d, c)]
    return vertices, np.asarray(faces, dtype=np.int64)


def trousers() -> SvgShape:
    """A closed outline on the body (x < 10) whose right edge strays for two points into the arm (x > 11)."""
    points = np.array([[2.0, 8.0], [9.8, 8.0], [9.8, 12.0], [11.3, 13.0], [11.3, 14.0], [9.8, 15.0], [9.8, 19.0],
                       [2.0, 19.0]])
    return SvgShape(points=points, commands="M" + "L" * 7 + "Z", attributes={"fill": "#223388"})


def bound(vertices: np.ndarray, faces: np.ndarray, shape: SvgShape) -> tuple[np.ndarray, np.ndarray]:
    return barycentric_binding(np.asarray(shape.points), vertices, faces)


def carried(vertices: np.ndarray, faces: np.ndarray, face: np.ndarray, bary: np.ndarray) -> np.ndarray:
    return (bary[:, :, None] * vertices[faces[face]]).sum(1)


def test_a_stray_stretch_is_bound_to_its_neighbours_side_and_stays_put_at_rest() -> None:
    vertices, faces = grid(14, 20, cut_column=10)
    shape = trousers()
    face, bary = bound(vertices, faces, shape)
    arm = vertices[:, 0] >= 11.0
    assert arm[faces[face[3:5]]].all()  # the stray points lie in the arm's faces
    new_face, new_bary, moved = rebind_across_cuts([shape], SIZE, vertices, faces, np.zeros(len(faces), np.int64),
                                                   face, bary)
    assert moved == 2
    assert not arm[faces[new_face[3:5]]].any()  # now in the body's
    np.testing.assert_array_equal(new_face[[0, 1, 2, 5, 6, 7]], face[[0, 1, 2, 5, 6, 7]])
    np.testing.assert_allclose(carried(vertices, faces, new_face, new_bary), shape.points, atol=1e-9)
    raised = vertices.copy()
    raised[arm] += (0.0, -20.0)  # the arm goes up; the body stays
    before = carried(raised, faces, face, bary)
    after = carried(raised, faces, new_face, new_bary)
    assert np.abs(before[3:5] - shape.points[3:5]).max() > 15.0  # the spike
    np.testing.assert_allclose(after, shape.points, atol=1e-9)  # no spike


def test_without_a_cut_nothing_moves() -> None:
    vertices, faces = grid(14, 20, cut_column=None)
    shape = trousers()
    face, bary = bound(vertices, faces, shape)
    new_face, new_bary, moved = rebind_across_cuts([shape], SIZE, vertices, faces, np.zeros(len(faces), np.int64),
                                                   face, bary)
    assert moved == 0
    np.testing.assert_array_equal(new_face, face)
    np.testing.assert_array_equal(new_bary, bary)


def test_an_outline_drawn_on_both_sides_of_the_cut_keeps_its_binding() -> None:
    """A long stretch on the arm (a shape drawn over both parts) is the arm's, not a stray."""
    vertices, faces = grid(14, 20, cut_column=10)
    points = np.array([[2.0, 8.0], [13.0, 8.0], [13.0, 19.0], [2.0, 19.0]])
    shape = SvgShape(points=points, commands="MLLLZ", attributes={"fill": "#000"})
    face, bary = bound(vertices, faces, shape)
    new_face, _, moved = rebind_across_cuts([shape], SIZE, vertices, faces, np.zeros(len(faces), np.int64),
                                            face, bary)
    assert moved == 0  # half of the outline across the cut: more than a stray stretch
    np.testing.assert_array_equal(new_face, face)


@pytest.mark.skipif(not (SHARED_CLIPARTS / "man_dance" / "man_dance.svg").is_file(), reason="needs ../shared")
def test_man_dances_trousers_follow_the_hip_when_the_arm_next_to_them_rises() -> None:
    """The AniClipart dancer's forearm hangs beside his trousers: the cut between them leaves a few
    trouser faces on the arm's side. Raising the arm must not take the trousers' outline along."""
    from flexiclip.clipart.load import load
    from flexiclip.mesh.build_mesh import build_mesh

    clipart = load(SHARED_CLIPARTS / "man_dance" / "man_dance.svg", size=256)
    mesh = build_mesh(clipart)
    points = np.concatenate([s.points for s in clipart.shapes])
    contained, _ = barycentric_binding(points, mesh.vertices, mesh.faces)
    assert (mesh.point_face != contained).sum() >= 3
    # bound again, nothing is left to move
    _, _, moved = rebind_across_cuts(clipart.shapes, 256, mesh.vertices, mesh.faces, mesh.face_layer,
                                     mesh.point_face, mesh.point_bary)
    assert moved == 0
    # the hand and forearm (within 25 px of the right wrist over the mesh: across the cut) rise 60 px
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    e = np.concatenate([mesh.faces[:, [0, 1]], mesh.faces[:, [1, 2]], mesh.faces[:, [2, 0]]])
    length = np.linalg.norm(mesh.vertices[e[:, 0]] - mesh.vertices[e[:, 1]], axis=1)
    graph = coo_matrix((length, (e[:, 0], e[:, 1])), shape=(mesh.num_vertices,) * 2).tocsr()
    on_forearm = dijkstra(graph, directed=False, indices=int(mesh.keypoint_ids[4])) < 25.0
    raised = mesh.vertices.copy()
    raised[on_forearm] += (0.0, -60.0)
    start = sum(len(s.points) for s in clipart.shapes[:2])
    trousers = slice(start, start + len(clipart.shapes[2].points))
    moved_outline = np.linalg.norm(mesh.bound_points(raised[None])[0][trousers] - points[trousers], axis=1)
    assert moved_outline.max() < 1e-6
    _, bary = barycentric_binding(points, mesh.vertices, mesh.faces)  # each point in the face containing it
    spiked = np.linalg.norm((bary[:, :, None] * raised[mesh.faces[contained]]).sum(1) - points, axis=1)
    assert spiked[trousers].max() > 30.0  # what it was


def test_a_segment_crosses_the_mesh_boundary_only_where_it_leaves_the_mesh() -> None:
    from flexiclip.mesh.rebind_across_cuts import _Mesh

    vertices, faces = grid(14, 20, cut_column=10)
    mesh = _Mesh(vertices, faces)
    p = np.array([[2.5, 5.5], [9.5, 12.5], [2.5, 0.5]])
    q = np.array([[8.5, 15.5], [11.5, 12.5], [13.5, 0.5]])  # in the body; across the cut; along the top row
    np.testing.assert_array_equal(mesh.crosses(p, q), [False, True, False])
