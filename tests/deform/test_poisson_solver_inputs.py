"""PoissonSolver: the rest accessors, the Jacobian cache per dtype, and the shapes, frame counts and devices that
solve and solve_handles accept or refuse (with their messages)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from flexiclip.deform.poisson_solver import PoissonSolver
from flexiclip.mesh.jacobians import jacobians, rest_edge_inverse

from tests.deform.test_poisson_solver import _small_mesh


@pytest.fixture(scope="module")
def solver() -> PoissonSolver:
    return PoissonSolver(_small_mesh(), backend="scipy")


def test_rest_vertices_and_keypoints_in_float32_by_default_or_as_asked(solver: PoissonSolver) -> None:
    mesh = solver.mesh
    for dtype in (None, torch.float64):
        v = solver.rest_vertices() if dtype is None else solver.rest_vertices(dtype)
        k = solver.rest_keypoints() if dtype is None else solver.rest_keypoints(dtype, "cpu")
        want = torch.float32 if dtype is None else dtype
        assert v.dtype == want and k.dtype == want and v.device.type == "cpu" == k.device.type
        np.testing.assert_array_equal(v.numpy(), np.asarray(mesh.vertices).astype(v.numpy().dtype))
        np.testing.assert_array_equal(k.numpy(), np.asarray(mesh.vertices)[np.asarray(mesh.keypoint_ids)]
                                      .astype(k.numpy().dtype))
    j0 = solver.rest_jacobians(torch.float64)
    assert j0.shape == (solver.num_faces, 2, 2) and torch.equal(j0, torch.eye(2, dtype=torch.float64).expand_as(j0))


def test_jacobians_are_cached_per_dtype(solver: PoissonSolver) -> None:
    rest = torch.as_tensor(solver.mesh.vertices, dtype=torch.float64) * 1.1 + 0.123456789
    first32 = solver.jacobians(rest.float())
    j64 = solver.jacobians(rest)
    assert first32.dtype == torch.float32 and j64.dtype == torch.float64
    # float32 vertices meet the rest inverses in float32 (the cache holds one per dtype)
    faces = torch.as_tensor(np.asarray(solver.mesh.faces))
    inverse32 = rest_edge_inverse(torch.as_tensor(solver.mesh.vertices, dtype=torch.float64), faces).float()
    assert torch.equal(first32, jacobians(rest.float(), inverse32, faces))
    fresh = PoissonSolver(solver.mesh, backend="scipy").jacobians(rest)  # float64 first
    assert torch.equal(j64, fresh)
    assert torch.equal(solver.jacobians(rest.float()), first32)


def test_solve_handles_accepts_frames_or_none_and_broadcasts_one(solver: PoissonSolver) -> None:
    nf, nc, nv = solver.num_faces, solver.num_handles, solver.num_vertices
    jac = solver.rest_jacobians(torch.float64)
    handles = solver.handle_targets(solver.rest_keypoints(torch.float64))
    moved = torch.stack([handles, handles + 1.0, handles * 0.5, handles - 2.0])  # 4 frames (not C = 3 handles)
    assert solver.solve_handles(jac, handles).shape == (nv, 2)  # neither has a frame axis
    single = solver.solve_handles(jac[None], handles[None])
    assert single.shape == (1, nv, 2)  # both with one frame: one frame, not two
    np.testing.assert_allclose(single[0].numpy(), solver.solve_handles(jac, handles).numpy(), atol=1e-9)
    three = solver.solve_handles(jac, moved)
    assert three.shape == (4, nv, 2)
    for k in range(4):
        np.testing.assert_allclose(three[k].numpy(), solver.solve_handles(jac, moved[k]).numpy(), atol=1e-9)
    np.testing.assert_allclose(solver.solve_handles(jac[None], moved).numpy(), three.numpy(), atol=1e-12)
    np.testing.assert_allclose(solver.solve_handles(jac.expand(4, nf, 2, 2), handles).numpy(),
                               solver.solve_handles(jac, handles).expand(4, nv, 2).numpy(), atol=1e-12)
    assert nc == moved.shape[1]


def test_solve_handles_refuses_wrong_shapes_frame_counts_and_devices(solver: PoissonSolver) -> None:
    nf, nc, m = solver.num_faces, solver.num_handles, solver.num_keypoints
    jac = solver.rest_jacobians(torch.float64)
    handles = solver.handle_targets(solver.rest_keypoints(torch.float64))
    cases = [
        (jac[None, None], handles, f"jacobians must be (N, {nf}, 2, 2), got (1, 1, {nf}, 2, 2)"),
        (jac[:-1], handles, f"jacobians must be (N, {nf}, 2, 2), got ({nf - 1}, 2, 2)"),
        (jac, handles[None, None], f"handle targets must be (N, {nc}, 2), got (1, 1, {nc}, 2)"),
        (jac, handles[:-1], f"handle targets must be (N, {nc}, 2), got ({nc - 1}, 2)"),
        (jac.expand(2, nf, 2, 2), handles.expand(3, nc, 2), "jacobians and targets have different frame counts [2, 3]"),
        (jac, handles.to("meta"), "jacobians and targets must be on the same device"),
    ]
    for j, h, message in cases:
        with pytest.raises(ValueError) as err:
            solver.solve_handles(j, h)
        assert str(err.value) == message
    with pytest.raises(ValueError) as err:
        solver.handle_targets(torch.zeros(m + 1, 2, dtype=torch.float64))
    assert str(err.value) == f"targets must be (..., {m}, 2), got ({m + 1}, 2)"
