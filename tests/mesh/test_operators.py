"""Mesh operators: gradient, areas, cotangent Laplacian, Jacobians."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from flexiclip.errors import MeshError
from flexiclip.mesh.cotangent_laplacian import cotangent_laplacian
from flexiclip.mesh.face_areas import face_areas
from flexiclip.mesh.gradient_operator import gradient_operator
from flexiclip.mesh.jacobians import jacobians, rest_edge_inverse

from tests._support.meshes import ccw_triangulation, closed_polygon


def _blob(n_boundary: int = 24, max_area: float = 60.0, offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Irregular star-shaped polygon meshed by ``triangle``; CCW faces (positive cross)."""
    t = np.linspace(0, 2 * np.pi, n_boundary, endpoint=False)
    r = 40.0 * (1.0 + 0.25 * np.sin(3 * t) + 0.1 * np.cos(5 * t))
    boundary = np.stack([100 + offset + r * np.cos(t), 90 + 0.7 * r * np.sin(t)], axis=1)
    return ccw_triangulation(boundary, closed_polygon(n_boundary), f"pq30a{max_area}")


def _polygon_area(points: np.ndarray) -> float:
    x, y = points[:, 0], points[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _cotangent_reference(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Dense cotangent Laplacian from the angle formula, independently of G."""
    lap = np.zeros((v.shape[0], v.shape[0]))
    for corner in range(3):
        o, i, j = f[:, corner], f[:, (corner + 1) % 3], f[:, (corner + 2) % 3]
        a, b = v[i] - v[o], v[j] - v[o]
        cot = (a * b).sum(1) / np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
        np.add.at(lap, (i, j), -0.5 * cot)
        np.add.at(lap, (j, i), -0.5 * cot)
    lap[np.diag_indices_from(lap)] = -lap.sum(1)
    return lap


def test_face_areas_positive_and_sum_to_polygon_area() -> None:
    v, f = _blob()
    areas = face_areas(v, f)
    assert areas.shape == (f.shape[0],) and np.all(areas > 0)
    boundary = v[:24]  # triangle keeps input vertices first and in order
    assert areas.sum() == pytest.approx(_polygon_area(boundary), rel=1e-12)
    assert np.allclose(face_areas(v, f[:, [0, 2, 1]]), areas)  # orientation-free


def test_degenerate_face_raises() -> None:
    v = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [0.0, 1.0]])
    f = np.array([[0, 1, 3], [0, 1, 2]])
    with pytest.raises(MeshError):
        face_areas(v, f)
    with pytest.raises(MeshError):
        gradient_operator(v, f)
    with pytest.raises(MeshError):
        rest_edge_inverse(torch.tensor(v), torch.tensor(f))


def test_gradient_of_linear_function_is_exact() -> None:
    v, f = _blob()
    grad = gradient_operator(v, f)
    assert grad.shape == (2 * f.shape[0], v.shape[0])
    a, b, c = 0.37, -1.9, 12.0
    g = (grad @ (a * v[:, 0] + b * v[:, 1] + c)).reshape(-1, 2)
    assert np.abs(g - np.array([a, b])).max() < 1e-12
    assert np.abs(grad @ np.ones(v.shape[0])).max() < 1e-12
    assert np.abs(grad @ v - np.tile(np.eye(2), (f.shape[0], 1))).max() < 1e-12


def test_cotangent_laplacian_matches_formula_and_is_psd() -> None:
    v, f = _blob(max_area=120.0)
    lap = cotangent_laplacian(v, f)
    dense = lap.toarray()
    assert np.abs(dense - _cotangent_reference(v, f)).max() < 1e-12
    assert np.abs(dense - dense.T).max() == 0.0
    eig = np.linalg.eigvalsh(dense)
    assert eig[0] > -1e-10 and abs(eig[0]) < 1e-10
    assert eig[1] > 1e-6  # connected mesh: null space = constants only
    assert np.abs(lap @ np.ones(v.shape[0])).max() < 1e-12


def test_laplacian_null_space_counts_components() -> None:
    v1, f1 = _blob(max_area=150.0)
    v2, f2 = _blob(max_area=150.0, offset=200.0)
    v = np.vstack([v1, v2])
    f = np.vstack([f1, f2 + v1.shape[0]])
    eig = np.linalg.eigvalsh(cotangent_laplacian(v, f).toarray())
    assert np.sum(np.abs(eig) < 1e-9) == 2 and eig[2] > 1e-6


def test_jacobians_of_affine_map_equal_the_matrix() -> None:
    v, f = _blob()
    rest = torch.tensor(v)
    faces = torch.tensor(f)
    inv = rest_edge_inverse(rest, faces)
    mats = torch.tensor([[[1.3, -0.4], [0.2, 0.8]], [[0.0, -1.0], [1.0, 0.0]]], dtype=torch.float64)
    shift = torch.tensor([[5.0, -7.0], [0.5, 2.0]], dtype=torch.float64)
    deformed = rest @ mats.transpose(1, 2) + shift[:, None]  # (2, V, 2)
    jac = jacobians(deformed, inv, faces)
    assert jac.shape == (2, f.shape[0], 2, 2)
    assert (jac - mats[:, None]).abs().max() < 1e-12
    batched = jacobians(deformed[None].expand(3, 2, -1, -1), inv, faces)
    assert batched.shape == (3, 2, f.shape[0], 2, 2)


def test_jacobians_agree_with_gradient_operator() -> None:
    v, f = _blob()
    rng = np.random.default_rng(0)
    deformed = v + rng.normal(scale=3.0, size=v.shape)
    jac = jacobians(torch.tensor(deformed), rest_edge_inverse(torch.tensor(v), torch.tensor(f)), torch.tensor(f))
    g = (gradient_operator(v, f) @ deformed).reshape(-1, 2, 2)  # [f, a, k] = ∂x_k/∂X_a
    assert np.abs(jac.numpy() - np.swapaxes(g, 1, 2)).max() < 1e-11


def test_jacobians_dtype_and_gradcheck() -> None:
    v, f = _blob(n_boundary=8, max_area=800.0)
    faces = torch.tensor(f)
    inv32 = rest_edge_inverse(torch.tensor(v, dtype=torch.float32), faces)
    assert inv32.dtype == torch.float32
    assert jacobians(torch.tensor(v, dtype=torch.float32), inv32, faces).dtype == torch.float32
    inv = rest_edge_inverse(torch.tensor(v), faces)
    x = (torch.tensor(v) + torch.randn(2, v.shape[0], 2, dtype=torch.float64)).requires_grad_()
    assert torch.autograd.gradcheck(lambda p: jacobians(p, inv, faces), (x,))
