"""The posing chain: ablation exactness, rest frame, gradients, a short optimisation."""

from __future__ import annotations


import numpy as np
import pytest
import torch

from flexiclip.deform.poisson_solver import PoissonSolver
from flexiclip.errors import FlexiClipError
from flexiclip.mesh.mesh import Mesh
from flexiclip.motion.motion_model import MotionModel
from flexiclip.motion.temporal_correction import TemporalConfig, TemporalCorrection
from flexiclip.motion.trajectory_mlp import BezierTrajectoryMLP, TrajectoryConfig

from tests._support.meshes import ellipse_mesh

N_FRAMES = 8
SIZE = 256




def _mesh(num_keypoints: int = 5, max_area: float = 300.0, seed: int = 0) -> Mesh:
    """Ellipse on a 256 px canvas, keypoints as vertices and as handles."""
    return ellipse_mesh(24, 100, 70, (0.2, 0.8), num_keypoints, max_area, seed)


@pytest.fixture(scope="module")
def mesh() -> Mesh:
    return _mesh()


@pytest.fixture(scope="module")
def solver(mesh: Mesh) -> PoissonSolver:
    return PoissonSolver(mesh)


def _model(
    mesh: Mesh,
    solver: PoissonSolver,
    temporal: TemporalConfig | None = TemporalConfig(),
    seed: int = 0,
    trajectory: TrajectoryConfig = TrajectoryConfig(hidden=32),
) -> MotionModel:
    torch.manual_seed(seed)
    rest = torch.tensor(mesh.vertices)
    kp = rest[torch.tensor(mesh.keypoint_ids)]
    traj = BezierTrajectoryMLP(kp, SIZE, trajectory)
    temp = TemporalCorrection(temporal).double() if temporal is not None else None
    return MotionModel(solver, traj, temp, rest, torch.tensor(mesh.faces), N_FRAMES, SIZE)


@pytest.mark.parametrize("temporal", [None, TemporalConfig(enabled=False)])
def test_without_temporal_the_final_mesh_is_the_spatial_one_exactly(
    mesh: Mesh, solver: PoissonSolver, temporal: TemporalConfig | None
) -> None:
    model = _model(mesh, solver, temporal, trajectory=TrajectoryConfig(hidden=32, init_scale=1.0))
    assert not model.temporal_enabled
    out = model()
    assert torch.equal(out.vertices, out.vertices_spatial)
    assert torch.equal(out.jacobians, out.jac_spatial)
    assert torch.equal(out.jac_temporal, torch.zeros_like(out.jac_spatial))
    assert (out.vertices[-1] - out.vertices[0]).abs().max() > 1.0  # it does move


def test_shapes_and_rest_first_frame(mesh: Mesh, solver: PoissonSolver) -> None:
    model = _model(mesh, solver)
    out = model()
    n, v, f, m = N_FRAMES, mesh.num_vertices, mesh.num_faces, len(mesh.keypoint_ids)
    assert out.keypoints.shape == (n, m, 2)
    assert out.vertices_spatial.shape == out.vertices.shape == (n, v, 2)
    for jac in (out.jac_spatial, out.jac_temporal, out.jacobians):
        assert jac.shape == (n, f, 2, 2)
    rest = torch.tensor(mesh.vertices)
    assert torch.equal(out.keypoints[0], rest[torch.tensor(mesh.keypoint_ids)])
    torch.testing.assert_close(out.vertices_spatial[0], rest, rtol=0, atol=1e-6)
    torch.testing.assert_close(out.jac_spatial[0], torch.eye(2, dtype=torch.float64).expand(f, 2, 2),
                               rtol=0, atol=1e-6)
    assert torch.equal(out.jac_temporal[0], torch.zeros(f, 2, 2, dtype=torch.float64))
    torch.testing.assert_close(out.jacobians, out.jac_spatial + out.jac_temporal, rtol=0, atol=0)
    # At initialisation J^R ≈ 0, so the final mesh is close to the posed one.
    assert (out.vertices - out.vertices_spatial).abs().max() < 0.5


def test_gradients_reach_trajectory_and_temporal_through_final_vertices(
    mesh: Mesh, solver: PoissonSolver
) -> None:
    model = _model(mesh, solver)
    out = model()
    weights = torch.randn(out.vertices.shape, dtype=torch.float64, generator=torch.Generator().manual_seed(3))
    (out.vertices * weights).sum().backward()
    assert model.temporal is not None
    for part in (model.trajectory, model.temporal):
        for name, p in part.named_parameters():
            assert p.grad is not None, name
            assert torch.isfinite(p.grad).all(), name
            assert p.grad.abs().max() > 0, name


def test_adam_moves_a_keypoint_towards_a_target(mesh: Mesh, solver: PoissonSolver) -> None:
    model = _model(mesh, solver)
    kid = int(mesh.keypoint_ids[2])
    target = torch.tensor(mesh.vertices[kid], dtype=torch.float64) + torch.tensor([15.0, -10.0], dtype=torch.float64)
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    losses = []
    for _ in range(50):
        opt.zero_grad()
        loss = (model().vertices[-1, kid] - target).square().sum()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert np.isfinite(losses).all()
    assert losses[-1] < 0.1 * losses[0]


def test_mismatched_parts_raise(mesh: Mesh, solver: PoissonSolver) -> None:
    rest = torch.tensor(mesh.vertices)
    faces = torch.tensor(mesh.faces)
    traj = BezierTrajectoryMLP(rest[:3], SIZE, TrajectoryConfig(hidden=8))
    with pytest.raises(FlexiClipError):
        MotionModel(solver, traj, None, rest, faces, N_FRAMES, SIZE)
    good = BezierTrajectoryMLP(rest[torch.tensor(mesh.keypoint_ids)], SIZE, TrajectoryConfig(hidden=8))
    with pytest.raises(FlexiClipError):
        MotionModel(solver, good, None, rest[:-1], faces, N_FRAMES, SIZE)
    with pytest.raises(FlexiClipError):
        MotionModel(solver, good, None, rest, faces, 0, SIZE)


def test_nearest_rotation_recovers_the_rotation_factor_and_has_gradients():
    from flexiclip.mesh.nearest_rotation import nearest_rotation

    gen = torch.Generator().manual_seed(0)
    theta = torch.rand(50, generator=gen, dtype=torch.float64) * 6.0 - 3.0
    rot = torch.stack([torch.stack([theta.cos(), -theta.sin()], -1), torch.stack([theta.sin(), theta.cos()], -1)], -2)
    a = torch.randn(50, 2, 2, generator=gen, dtype=torch.float64)
    spd = a @ a.transpose(1, 2) + 0.5 * torch.eye(2, dtype=torch.float64)  # symmetric positive definite
    torch.testing.assert_close(nearest_rotation(rot @ spd), rot)
    j = (rot @ spd)[:4].clone().requires_grad_(True)
    assert torch.autograd.gradcheck(nearest_rotation, (j,))


def test_rotation_aware_posing_keeps_a_rotated_mesh_rigid():
    """Rotating every keypoint by 60°: J0 = I posing shears; iterations recover the rotation."""
    import math

    from flexiclip.deform.poisson_solver import PoissonSolver
    from flexiclip.motion.motion_model import MotionModel
    from flexiclip.motion.trajectory_mlp import BezierTrajectoryMLP, TrajectoryConfig

    mesh = _mesh()
    rest = torch.as_tensor(mesh.vertices, dtype=torch.float64)
    faces = torch.as_tensor(mesh.faces)
    kp = rest[torch.as_tensor(mesh.keypoint_ids)]
    solver = PoissonSolver(mesh)
    c, s = math.cos(math.pi / 3), math.sin(math.pi / 3)
    rot = torch.tensor([[c, -s], [s, c]], dtype=torch.float64)
    centre = rest.mean(0)
    moved = (kp - centre) @ rot.T + centre
    rigid = (rest - centre) @ rot.T + centre
    errors = []
    for iterations in (0, 3, 10):
        traj = BezierTrajectoryMLP(kp.float(), 256, TrajectoryConfig()).double()
        model = MotionModel(solver, traj, None, rest, faces, 2, 256, posing_iterations=iterations)
        traj.keypoint_trajectories = lambda n: torch.stack([kp, moved])
        out = model()
        errors.append(float((out.vertices[1] - rigid).norm(dim=-1).max()))
    # local/global iterations converge geometrically (measured ~0.7 per iteration here)
    assert errors[0] > errors[1] > errors[2] and errors[2] < 0.05 * errors[0], errors
