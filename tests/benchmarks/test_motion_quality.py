"""benchmarks/quality/motion_quality: joints of the drawing carried through a run's meshes."""

from __future__ import annotations

import numpy as np

from benchmarks.quality.motion_quality import carry_points


def _grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    xs, ys = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0))
    verts = np.stack([xs.ravel(), ys.ravel()], 1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    faces = [(idx[r, c], idx[r + 1, c], idx[r, c + 1]) for r in range(n) for c in range(n)]
    faces += [(idx[r, c + 1], idx[r + 1, c], idx[r + 1, c + 1]) for r in range(n) for c in range(n)]
    return verts, np.asarray(faces)


def test_points_follow_an_affine_motion_of_the_mesh_exactly() -> None:
    verts, faces = _grid(4)
    rng = np.random.default_rng(0)
    points = rng.uniform(0.1, 3.9, size=(7, 2))
    mats = [np.eye(2), np.array([[0.0, -1.0], [1.0, 0.0]]), np.array([[1.3, 0.2], [-0.1, 0.8]])]
    shifts = [np.zeros(2), np.array([5.0, -2.0]), np.array([-1.0, 3.0])]
    frames = np.stack([verts @ m.T + t for m, t in zip(mats, shifts)])
    carried = carry_points(points, verts, faces, frames)
    want = np.stack([points @ m.T + t for m, t in zip(mats, shifts)])
    np.testing.assert_allclose(carried, want, atol=1e-9)


def test_a_point_in_one_moved_face_moves_with_that_face_only() -> None:
    verts, faces = _grid(2)
    frames = np.stack([verts, verts.copy()])
    frames[1, 8] += [4.0, 0.0]  # the corner vertex (2, 2) moves
    near, far = np.array([1.9, 1.95]), np.array([0.2, 0.3])
    carried = carry_points(np.stack([near, far]), verts, faces, frames)
    assert carried[1, 0, 0] > near[0] + 2.0  # mostly that corner's weight
    np.testing.assert_allclose(carried[1, 1], far)  # untouched
