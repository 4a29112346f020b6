"""Barycentric binding: exact at rest, robust on edges and vertices, affine covariant."""

from __future__ import annotations

import numpy as np
import pytest

from flexiclip.errors import MeshError
from flexiclip.mesh.barycentric_binding import barycentric_binding


def _grid(n: int = 6, jitter: float = 0.2, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A jittered ``n x n`` grid over [0, 10]², two CCW triangles per cell."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 10.0, n)
    x, y = np.meshgrid(t, t)
    v = np.stack([x.ravel(), y.ravel()], 1)
    inner = (v[:, 0] > 0) & (v[:, 0] < 10) & (v[:, 1] > 0) & (v[:, 1] < 10)
    v[inner] += rng.uniform(-jitter, jitter, (inner.sum(), 2)) * (10 / (n - 1))
    f = []
    for i in range(n - 1):
        for j in range(n - 1):
            a, b, c, d = i * n + j, i * n + j + 1, (i + 1) * n + j + 1, (i + 1) * n + j
            f += [[a, b, c], [a, c, d]]
    return v, np.array(f, dtype=np.int64)


def _reproduce(v: np.ndarray, f: np.ndarray, face: np.ndarray, bary: np.ndarray) -> np.ndarray:
    return (v[f[face]] * bary[..., None]).sum(1)


def test_random_interior_points_exact_and_in_range() -> None:
    v, f = _grid()
    pts = np.random.default_rng(1).uniform(0, 10, (500, 2))
    face, bary = barycentric_binding(pts, v, f)
    assert face.dtype == np.int64 and bary.shape == (500, 3)
    np.testing.assert_allclose(_reproduce(v, f, face, bary), pts, atol=1e-12, rtol=0)
    np.testing.assert_allclose(bary.sum(1), 1.0, atol=1e-13)
    assert bary.min() >= -1e-7 and bary.max() <= 1 + 2e-7


def test_points_on_vertices_and_edges() -> None:
    v, f = _grid()
    edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    w = np.random.default_rng(2).uniform(0, 1, (len(edges), 1))
    on_edges = v[edges[:, 0]] * w + v[edges[:, 1]] * (1 - w)
    midpoints = 0.5 * (v[edges[:, 0]] + v[edges[:, 1]])
    pts = np.concatenate([v, on_edges, midpoints])  # includes the outer boundary
    face, bary = barycentric_binding(pts, v, f)
    np.testing.assert_allclose(_reproduce(v, f, face, bary), pts, atol=1e-12, rtol=0)
    assert bary.min() >= -1e-6 and bary.max() <= 1 + 1e-6
    # a point on a vertex is carried by that vertex alone
    corner = bary[: len(v)]
    assert np.allclose(corner.max(1), 1.0, atol=1e-9)
    assert (f[face[: len(v)], corner.argmax(1)] == np.arange(len(v))).all()


def test_binding_follows_affine_deformation() -> None:
    v, f = _grid()
    pts = np.random.default_rng(3).uniform(0, 10, (200, 2))
    face, bary = barycentric_binding(pts, v, f)
    a = np.array([[1.3, -0.4], [0.2, 0.8]])
    b = np.array([5.0, -2.0])
    np.testing.assert_allclose(_reproduce(v @ a.T + b, f, face, bary), pts @ a.T + b, atol=1e-11)


def test_face_found_matches_brute_force_containment() -> None:
    v, f = _grid(n=5, jitter=0.3, seed=4)
    pts = np.random.default_rng(5).uniform(0.01, 9.99, (60, 2))
    face, _ = barycentric_binding(pts, v, f)
    for p, k in zip(pts, face):
        a, b, c = v[f[k]]
        m = np.array([b - a, c - a]).T
        l1, l2 = np.linalg.solve(m, p - a)
        assert min(1 - l1 - l2, l1, l2) >= -1e-9


def test_fallback_when_nearest_centroids_miss() -> None:
    # one huge triangle beside a fan of tiny ones: the nearest centroid of a point
    # deep in the big triangle belongs to a tiny face
    big = np.array([[0.0, 0.0], [100.0, 0.0], [0.0, 100.0]])
    small = np.array([[60.0, 41.0], [61.0, 41.0], [60.0, 42.0], [61, 42]])
    v = np.concatenate([big, small])
    f = np.array([[0, 1, 2], [3, 4, 5], [4, 6, 5]])
    pts = np.array([[55.0, 40.0], [1.0, 1.0]])
    face, bary = barycentric_binding(pts, v, f, neighbours=1)
    assert (face == 0).all()
    np.testing.assert_allclose(_reproduce(v, f, face, bary), pts, atol=1e-12)


def test_candidate_faces_restrict_the_binding() -> None:
    v, f = _grid()
    left = np.flatnonzero(v[f].mean(1)[:, 0] < 5.0)
    pts = np.array([[1.0, 1.0], [3.0, 7.0]])
    face, bary = barycentric_binding(pts, v, f, candidate_faces=left)
    assert np.isin(face, left).all()
    np.testing.assert_allclose(_reproduce(v, f, face, bary), pts, atol=1e-12)
    with pytest.raises(MeshError, match="outside the mesh"):
        barycentric_binding(np.array([[9.0, 5.0]]), v, f, candidate_faces=left)


def test_point_outside_is_a_mesh_error() -> None:
    v, f = _grid()
    with pytest.raises(MeshError, match=r"point \(10\.500, 5\.000\) lies outside the mesh") as err:
        barycentric_binding(np.array([[5.0, 5.0], [10.5, 5.0]]), v, f)
    assert "\n" not in str(err.value)


def test_empty_points() -> None:
    v, f = _grid()
    face, bary = barycentric_binding(np.zeros((0, 2)), v, f)
    assert face.shape == (0,) and bary.shape == (0, 3)
