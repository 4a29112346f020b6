"""The posing chain step by step against the module docs' formulas: the temporal correction,
the loop's mirrored correction, warm-started posing, dtypes, the checks and their messages."""

from __future__ import annotations

import re

import pytest
import torch

from flexiclip.deform.poisson_solver import PoissonSolver
from flexiclip.errors import FlexiClipError
from flexiclip.mesh.jacobians import jacobians, rest_edge_inverse
from flexiclip.mesh.mesh import Mesh
from flexiclip.mesh.nearest_rotation import nearest_rotation
from flexiclip.motion.motion_model import MotionModel
from flexiclip.motion.temporal_correction import TemporalConfig, TemporalCorrection, face_context
from flexiclip.motion.trajectory_mlp import BezierTrajectoryMLP, TrajectoryConfig

from tests._support.meshes import ellipse_mesh

SIZE = 256
N = 6


@pytest.fixture(scope="module")
def mesh() -> Mesh:
    return ellipse_mesh(16, 100, 70, (0.2, 0.8), 4, 900.0, seed=2)


@pytest.fixture(scope="module")
def solver(mesh: Mesh) -> PoissonSolver:
    return PoissonSolver(mesh)


def _parts(mesh: Mesh, looping: bool = False, dtype: torch.dtype = torch.float64,
           seed: int = 0) -> tuple[BezierTrajectoryMLP, torch.Tensor, torch.Tensor]:
    torch.manual_seed(seed)
    rest = torch.tensor(mesh.vertices, dtype=dtype)
    traj = BezierTrajectoryMLP(rest[torch.tensor(mesh.keypoint_ids)], SIZE,
                               TrajectoryConfig(hidden=16, init_scale=2.0, looping=looping))
    return traj, rest, torch.tensor(mesh.faces)


def _temporal(dtype: torch.dtype = torch.float64, enabled: bool = True) -> TemporalCorrection:
    torch.manual_seed(7)
    # a correction large enough to see (the default init keeps it near 0)
    return TemporalCorrection(TemporalConfig(hidden=16, key_dim=8, init_scale=1.0, enabled=enabled)).to(dtype)


def test_the_chain_is_the_documented_composition(mesh: Mesh, solver: PoissonSolver) -> None:
    traj, rest, faces = _parts(mesh)
    temporal = _temporal()
    model = MotionModel(solver, traj, temporal, rest, faces, N, SIZE, posing_iterations=2)
    assert model.temporal_enabled
    out = model()
    p = traj.keypoint_trajectories(N)
    torch.testing.assert_close(out.keypoints, p, rtol=0, atol=0)
    inverse = rest_edge_inverse(rest, faces)
    torch.testing.assert_close(model.rest_inverse, inverse, rtol=0, atol=0)
    v = solver.solve(solver.rest_jacobians(dtype=torch.float64).expand(N, mesh.num_faces, 2, 2), p)
    for _ in range(2):  # the rotation-aware re-solves
        v = solver.solve(nearest_rotation(jacobians(v, inverse, faces)), p)
    torch.testing.assert_close(out.vertices_spatial, v, rtol=0, atol=1e-10)
    jac_p = jacobians(v, inverse, faces)
    torch.testing.assert_close(out.jac_spatial, jac_p, rtol=0, atol=1e-10)
    context = face_context(rest, faces, SIZE, temporal.config.context_frequencies)
    torch.testing.assert_close(model.context, context, rtol=0, atol=0)
    jac_r = temporal(jac_p, context)
    assert float(jac_r[1:].detach().abs().max()) > 1e-3  # a real correction
    torch.testing.assert_close(out.jac_temporal, jac_r, rtol=0, atol=1e-10)
    torch.testing.assert_close(out.jacobians, jac_p + jac_r, rtol=0, atol=1e-10)
    torch.testing.assert_close(out.vertices, solver.solve(jac_p + jac_r, p), rtol=0, atol=1e-9)
    assert float((out.vertices - out.vertices_spatial).detach().abs().max()) > 1e-3


def test_a_looping_clip_mirrors_its_correction_about_the_seam(mesh: Mesh, solver: PoissonSolver) -> None:
    traj, rest, faces = _parts(mesh, looping=True)
    temporal = _temporal()
    model = MotionModel(solver, traj, temporal, rest, faces, N, SIZE)
    out = model()
    full = temporal(out.jac_spatial, model.context)
    for t in range(N):
        torch.testing.assert_close(out.jac_temporal[t], full[min(t, N - t)], rtol=0, atol=0)
    assert float((out.jac_temporal[N - 1] - full[N - 1]).detach().abs().max()) > 1e-6  # the mirror does change frames
    torch.testing.assert_close(out.vertices, solver.solve(out.jac_spatial + out.jac_temporal, out.keypoints),
                               rtol=0, atol=1e-9)


def test_frames_per_call_default_to_the_constructions(mesh: Mesh, solver: PoissonSolver) -> None:
    traj, rest, faces = _parts(mesh)
    model = MotionModel(solver, traj, _temporal(), rest, faces, N, SIZE)
    assert model.num_frames == N and model.size == SIZE
    assert model().vertices.shape[0] == N
    three = model(3)
    assert [t.shape[0] for t in (three.keypoints, three.vertices, three.jac_temporal)] == [3, 3, 3]


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_outputs_follow_the_trajectorys_dtype(mesh: Mesh, solver: PoissonSolver, dtype: torch.dtype) -> None:
    traj, rest, faces = _parts(mesh, dtype=dtype)
    out = MotionModel(solver, traj, _temporal(dtype), rest, faces, N, SIZE)()
    for t in (out.keypoints, out.vertices_spatial, out.jac_spatial, out.jac_temporal, out.jacobians, out.vertices):
        assert t is not None and t.dtype == dtype


def test_the_buffers_are_copies_and_faces_are_int64(mesh: Mesh, solver: PoissonSolver) -> None:
    traj, rest, faces = _parts(mesh)
    rest = rest.clone().requires_grad_(True)
    model = MotionModel(solver, traj, None, rest, faces.int(), N, SIZE)
    assert model.faces.dtype == torch.int64 and torch.equal(model.faces, faces)
    assert model.context is None and not model.rest_vertices.requires_grad
    with torch.no_grad():
        rest += 1.0
    torch.testing.assert_close(model.rest_vertices, torch.tensor(mesh.vertices), rtol=0, atol=0)
    assert "rest_inverse" in model.state_dict() and "faces" in model.state_dict()


def _cold(mesh: Mesh, solver: PoissonSolver, iterations: int) -> torch.Tensor:
    traj, rest, faces = _parts(mesh)
    return MotionModel(solver, traj, None, rest, faces, N, SIZE, posing_iterations=iterations)().vertices_spatial


def test_warm_start_keeps_the_last_rotations_and_runs_warm_iterations(mesh: Mesh, solver: PoissonSolver) -> None:
    traj, rest, faces = _parts(mesh)
    model = MotionModel(solver, traj, None, rest, faces, N, SIZE, posing_iterations=3, warm_iterations=1)
    assert model.warm_rotations is None
    first = model()
    torch.testing.assert_close(first.vertices_spatial, _cold(mesh, solver, 3), rtol=0, atol=0)  # cold first call
    kept = model.warm_rotations
    assert kept is not None and not kept.requires_grad
    torch.testing.assert_close(kept, nearest_rotation(first.jac_spatial), rtol=0, atol=0)
    second = model()  # from the kept rotations, one re-solve
    p = first.keypoints
    v = solver.solve(kept, p)
    v = solver.solve(nearest_rotation(jacobians(v, model.rest_inverse, faces)), p)
    torch.testing.assert_close(second.vertices_spatial, v, rtol=0, atol=1e-10)
    assert float((second.vertices_spatial - first.vertices_spatial).detach().abs().max()) > 1e-9  # not the cold pose
    model.reset_warm_start()
    assert model.warm_rotations is None
    torch.testing.assert_close(model().vertices_spatial, first.vertices_spatial, rtol=0, atol=0)
    # another frame count does not fit the kept rotations: cold again
    model()
    torch.testing.assert_close(model(4).vertices_spatial, MotionModel(
        solver, _parts(mesh)[0], None, rest, faces, 4, SIZE, posing_iterations=3)().vertices_spatial, rtol=0, atol=0)


def test_warm_start_needs_fewer_warm_than_cold_iterations_and_some_posing(mesh: Mesh, solver: PoissonSolver) -> None:
    traj, rest, faces = _parts(mesh)
    same = MotionModel(solver, traj, None, rest, faces, N, SIZE, posing_iterations=2, warm_iterations=2)
    cold = _cold(mesh, solver, 2)
    for _ in range(2):  # warm_iterations >= posing_iterations: every call is cold
        torch.testing.assert_close(same().vertices_spatial, cold, rtol=0, atol=0)
    never = MotionModel(solver, traj, None, rest, faces, N, SIZE, posing_iterations=2)
    never()
    assert never.warm_rotations is None  # warm_iterations None: nothing kept
    plain = MotionModel(solver, traj, None, rest, faces, N, SIZE, posing_iterations=0, warm_iterations=0)
    plain()
    assert plain.warm_rotations is None  # the paper's J0 = I posing has no rotations to keep
    zero = MotionModel(solver, traj, None, rest, faces, N, SIZE, posing_iterations=2, warm_iterations=0)
    zero()
    kept = zero.warm_rotations
    assert kept is not None
    torch.testing.assert_close(zero().vertices_spatial, solver.solve(kept, zero.trajectory.keypoint_trajectories(N)),
                               rtol=0, atol=1e-10)  # zero warm iterations: just the solve from the kept rotations


def test_kept_rotations_of_another_dtype_are_not_used(mesh: Mesh, solver: PoissonSolver) -> None:
    traj, rest, faces = _parts(mesh)
    model = MotionModel(solver, traj, None, rest, faces, N, SIZE, posing_iterations=3, warm_iterations=1)
    first = model()
    assert model.warm_rotations is not None
    model.warm_rotations = model.warm_rotations.float()
    torch.testing.assert_close(model().vertices_spatial, first.vertices_spatial, rtol=0, atol=0)


def test_bad_parts_are_refused_with_their_message(mesh: Mesh, solver: PoissonSolver) -> None:
    traj, rest, faces = _parts(mesh)
    v, f, m = mesh.num_vertices, mesh.num_faces, len(mesh.keypoint_ids)

    def refused(message: str, **kw: object) -> None:
        args: dict = {"solver": solver, "trajectory": traj, "temporal": None, "rest_vertices": rest,
                      "faces": faces, "num_frames": N, "size": SIZE, **kw}
        with pytest.raises(FlexiClipError, match=re.escape(message)):
            MotionModel(**args)

    refused("posing_iterations must be >= 0, got -1", posing_iterations=-1)
    refused("warm_iterations must be >= 0, got -2", warm_iterations=-2)
    refused("num_frames must be at least 1, got 0", num_frames=0)
    refused(f"rest_vertices ({v - 1}, 2) do not match the solver's mesh ({v} vertices); build both from the "
            "same mesh", rest_vertices=rest[:-1])
    refused(f"rest_vertices ({v},) do not match", rest_vertices=rest[:, 0])
    refused(f"rest_vertices ({v}, 3) do not match", rest_vertices=torch.zeros(v, 3, dtype=torch.float64))
    refused(f"faces ({f - 1}, 3) do not match the solver's mesh ({f} faces); build both from the same mesh",
            faces=faces[:-1])
    refused(f"faces ({3 * f},) do not match", faces=faces.reshape(-1))
    refused(f"faces ({f}, 2) do not match", faces=faces[:, :2])
    fewer = BezierTrajectoryMLP(rest[:2], SIZE, TrajectoryConfig(hidden=8))
    refused(f"trajectory has 2 keypoints but the mesh has {m}; build both from the same rig", trajectory=fewer)
    wide = TemporalCorrection(TemporalConfig(hidden=16, key_dim=8), context_dim=5).double()
    refused("temporal module expects a 5-wide face context, face_context gives", temporal=wide)
    # the smallest valid values
    one = MotionModel(solver, traj, None, rest, faces, 1, SIZE, posing_iterations=0, warm_iterations=0)
    assert one().vertices.shape == (1, v, 2) and one.warm_iterations == 0 and one.posing_iterations == 0


def test_the_default_posing_is_the_papers(mesh: Mesh, solver: PoissonSolver) -> None:
    traj, rest, faces = _parts(mesh)
    model = MotionModel(solver, traj, None, rest, faces, N, SIZE)
    assert model.posing_iterations == 0 and model.warm_iterations is None
    torch.testing.assert_close(model().vertices_spatial, _cold(mesh, solver, 0), rtol=0, atol=0)
    assert float((_cold(mesh, solver, 1) - _cold(mesh, solver, 0)).detach().abs().max()) > 1e-6  # one re-solve differs


def test_one_posing_iteration_already_keeps_its_rotations(mesh: Mesh, solver: PoissonSolver) -> None:
    traj, rest, faces = _parts(mesh)
    model = MotionModel(solver, traj, None, rest, faces, N, SIZE, posing_iterations=1, warm_iterations=0)
    first = model()
    assert model.warm_rotations is not None
    torch.testing.assert_close(model.warm_rotations, nearest_rotation(first.jac_spatial), rtol=0, atol=0)


def test_the_face_context_uses_the_temporal_modules_frequencies(mesh: Mesh, solver: PoissonSolver) -> None:
    traj, rest, faces = _parts(mesh)
    torch.manual_seed(7)
    temporal = TemporalCorrection(TemporalConfig(hidden=16, key_dim=8, context_frequencies=2)).double()
    model = MotionModel(solver, traj, temporal, rest, faces, N, SIZE)
    torch.testing.assert_close(model.context, face_context(rest, faces, SIZE, 2), rtol=0, atol=0)
    assert model.context.shape == (mesh.num_faces, temporal.context_dim)


def test_a_float64_mesh_under_a_float32_trajectory_gives_float32(mesh: Mesh, solver: PoissonSolver) -> None:
    traj, _, faces = _parts(mesh, dtype=torch.float32)
    rest64 = torch.tensor(mesh.vertices, dtype=torch.float64)
    model = MotionModel(solver, traj, _temporal(torch.float32), rest64, faces, N, SIZE)
    assert model.context.dtype == torch.float64
    out = model()
    assert out.jac_temporal is not None and out.jac_temporal.dtype == out.vertices.dtype == torch.float32


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_cuda_matches_cpu(mesh: Mesh, solver: PoissonSolver) -> None:
    """Built from CUDA parts (faces left on the CPU), a looping model runs on CUDA throughout."""
    models = {}
    for device in ("cpu", "cuda"):
        traj, rest, faces = _parts(mesh, looping=True)
        models[device] = MotionModel(solver, traj.to(device), _temporal().to(device), rest.to(device), faces, N, SIZE,
                                     posing_iterations=2, warm_iterations=1)
    assert models["cuda"].faces.device.type == "cuda"
    for _ in range(2):  # cold, then warm
        cpu, gpu = models["cpu"](), models["cuda"]()
        for name in ("keypoints", "vertices_spatial", "jac_spatial", "jac_temporal", "jacobians", "vertices"):
            a, b = getattr(cpu, name), getattr(gpu, name)
            assert b.device.type == "cuda", name
            torch.testing.assert_close(b.cpu(), a, rtol=1e-6, atol=1e-6)
