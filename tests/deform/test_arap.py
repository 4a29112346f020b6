"""Two-step ARAP baseline: exact rest/rigid reproduction, handles, gradients, bending."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from flexiclip.deform.arap import ARAPDeformer
from flexiclip.deform.poisson_solver import PoissonSolver
from flexiclip.errors import MeshError
from flexiclip.mesh.mesh import Mesh

from tests._support.meshes import closed_polygon, ellipse, keypoint_mesh


def _disk(n_boundary: int = 32, max_area: float = 120.0, num_keys: int = 8) -> Mesh:
    a = np.linspace(0, 2 * np.pi, num_keys, endpoint=False) + 0.3
    keys = np.stack([128 + 55 * np.cos(a), 128 + 40 * np.sin(a)], axis=1)
    return keypoint_mesh(ellipse(n_boundary, 90, 70), closed_polygon(n_boundary), keys, f"pq30a{max_area}")


def _bar(length: float = 160.0, height: float = 20.0) -> Mesh:
    corners = np.array([[0, 0], [length, 0], [length, height], [0, height]], dtype=np.float64)
    keys = np.array([[4, 4], [4, height - 4], [length - 4, 4], [length - 4, height - 4]], dtype=np.float64)
    return keypoint_mesh(corners, closed_polygon(4), keys, "pq30a12")


def _rigid(points: torch.Tensor, theta: float, shift: tuple[float, float]) -> torch.Tensor:
    rot = torch.tensor([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]],
                       dtype=points.dtype)
    return points @ rot.T + torch.tensor(shift, dtype=points.dtype)


def _edge_length_change(mesh: Mesh, vertices: torch.Tensor) -> float:
    """Mean relative change of edge lengths from the rest mesh."""
    f = torch.tensor(mesh.faces)
    e = torch.cat([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    rest = torch.tensor(mesh.vertices)
    l0 = (rest[e[:, 0]] - rest[e[:, 1]]).norm(dim=1)
    return float(((vertices[e[:, 0]] - vertices[e[:, 1]]).norm(dim=1) - l0).abs().div(l0).mean())


def test_rest_targets_reproduce_rest_mesh() -> None:
    mesh = _disk()
    arap = ARAPDeformer(mesh)
    rest = torch.tensor(mesh.vertices)
    out = arap(rest[torch.tensor(mesh.keypoint_ids)][None].expand(2, -1, -1))
    assert out.shape == (2, mesh.num_vertices, 2)
    assert (out - rest).abs().max() < 1e-6


def test_rigid_motion_of_handles_moves_mesh_rigidly() -> None:
    mesh = _disk()
    arap = ARAPDeformer(mesh)
    rest = torch.tensor(mesh.vertices)
    kp = rest[torch.tensor(mesh.keypoint_ids)]
    motions = [(0.4, (12.0, -5.0)), (-2.0, (-40.0, 3.0)), (math.pi, (0.0, 0.0))]
    out = arap(torch.stack([_rigid(kp, th, sh) for th, sh in motions]))
    expected = torch.stack([_rigid(rest, th, sh) for th, sh in motions])
    assert (out - expected).abs().max() < 1e-6


def test_handles_land_near_targets_and_batch_is_per_frame() -> None:
    mesh = _disk()
    arap = ARAPDeformer(mesh)
    kp = torch.tensor(mesh.vertices[mesh.keypoint_ids])
    gen = torch.Generator().manual_seed(0)
    targets = kp + 15.0 * torch.randn(3, len(kp), 2, generator=gen, dtype=torch.float64)
    out = arap(targets)
    assert (out[:, torch.tensor(mesh.keypoint_ids)] - targets).norm(dim=-1).max() < 0.1
    single = torch.cat([arap(targets[i : i + 1]) for i in range(3)])
    assert torch.allclose(out, single, atol=1e-10)


def test_bending_a_bar_keeps_edge_lengths_better_than_linear() -> None:
    mesh = _bar()
    radius = 160.0 / (math.pi / 2)  # quarter circle of the bar's length
    kp = torch.tensor(mesh.vertices[mesh.keypoint_ids])
    angle, r = kp[:, 0] / radius, radius + kp[:, 1]
    targets = torch.stack([r * torch.sin(angle), r * torch.cos(angle) - radius], dim=1)[None]
    arap_out = ARAPDeformer(mesh)(targets)[0]
    poisson = PoissonSolver(mesh)
    linear_out = poisson.solve(poisson.rest_jacobians(torch.float64), targets)[0]
    arap_err, linear_err = _edge_length_change(mesh, arap_out), _edge_length_change(mesh, linear_out)
    assert arap_err < 0.06 and arap_err < 0.3 * linear_err
    assert (arap_out[torch.tensor(mesh.keypoint_ids)] - targets[0]).norm(dim=-1).max() < 0.05
    # no fold-overs: every triangle keeps its orientation
    tri = arap_out[torch.tensor(mesh.faces)]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    assert bool((e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] > 0).all())


@pytest.mark.parametrize("backend", ["cholespy", "scipy"])
def test_gradcheck_in_targets(backend: str) -> None:
    mesh = _disk(n_boundary=8, max_area=2000.0, num_keys=3)
    arap = ARAPDeformer(mesh, constraint_weight=30.0, backend=backend)
    kp = torch.tensor(mesh.vertices[mesh.keypoint_ids])
    gen = torch.Generator().manual_seed(1)
    targets = (kp + 5.0 * torch.randn(2, 3, 2, generator=gen, dtype=torch.float64)).requires_grad_()
    assert torch.autograd.gradcheck(arap, (targets,))


def test_float32_and_single_handle_part() -> None:
    """A part with one handle translates rigidly with it; float32 in gives float32 out."""
    a = _disk(n_boundary=12, max_area=400.0, num_keys=3)
    v = np.vstack([a.vertices, a.vertices + [250.0, 0.0]])
    f = np.vstack([a.faces, a.faces + a.num_vertices])
    extra = a.num_vertices + int(a.keypoint_ids[0])
    mesh = Mesh(
        vertices=v, faces=f, keypoint_ids=a.keypoint_ids, handle_vertex=np.r_[a.handle_vertex, extra],
        handle_keypoint=np.r_[a.handle_keypoint, 2], handle_offset=np.vstack([a.handle_offset,
                                                                              v[extra] - v[a.keypoint_ids[2]]]),
        face_layer=np.zeros(len(f), np.int64),
    )
    arap = ARAPDeformer(mesh)
    kp = torch.tensor(v[mesh.keypoint_ids])
    targets = kp.clone()
    targets[2] += torch.tensor([7.0, -3.0], dtype=torch.float64)
    out = arap(targets[None])[0]
    second = torch.tensor(v[a.num_vertices :]) + torch.tensor([7.0, -3.0], dtype=torch.float64)
    assert (out[a.num_vertices :] - second).abs().max() < 1e-6
    out32 = arap(targets[None].float())
    assert out32.dtype == torch.float32 and (out32[0].double() - out).abs().max() < 1e-4


def test_part_without_handle_raises() -> None:
    a = _disk(n_boundary=12, max_area=400.0, num_keys=3)
    mesh = Mesh(
        vertices=np.vstack([a.vertices, a.vertices + [250.0, 0.0]]),
        faces=np.vstack([a.faces, a.faces + a.num_vertices]), keypoint_ids=a.keypoint_ids,
        handle_vertex=a.handle_vertex, handle_keypoint=a.handle_keypoint, handle_offset=a.handle_offset,
        face_layer=np.zeros(2 * len(a.faces), np.int64),
    )
    with pytest.raises(MeshError):
        ARAPDeformer(mesh)
