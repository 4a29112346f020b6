"""handle_targets and tip_handles: ends of parts turn with their bone; the rest pose is the rest mesh."""

from __future__ import annotations

import numpy as np
import torch

from flexiclip.clipart.load import load
from flexiclip.deform.poisson_solver import PoissonSolver
from flexiclip.mesh.build_mesh import MeshConfig, build_mesh
from flexiclip.mesh.handle_targets import handle_targets
from flexiclip.mesh.tip_handles import tip_handles
from tests._support.cliparts import EXAMPLES


def _rotation(a: float) -> np.ndarray:
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def _case() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    rest = rng.normal(size=(5, 2)) * 10
    hk = np.array([0, 1, 2, 2])
    offset = rng.normal(size=(4, 2))
    parent = np.array([[-1, -1], [0, -1], [3, 4], [1, -1]])
    return rest, hk, offset, parent


def test_rest_keypoints_give_the_rest_targets() -> None:
    rest, hk, offset, parent = _case()
    np.testing.assert_allclose(handle_targets(rest, rest, hk, offset, parent), rest[hk] + offset, atol=1e-12)


def test_a_rigid_motion_of_the_rig_moves_turning_handles_rigidly() -> None:
    rest, hk, offset, parent = _case()
    rot = _rotation(0.7)
    moved = rest @ rot.T + [3.0, -2.0]
    turning = (parent >= 0).any(axis=1)
    want = moved[hk] + np.where(turning[:, None], offset @ rot.T, offset)
    np.testing.assert_allclose(handle_targets(moved, rest, hk, offset, parent), want, atol=1e-12)
    out = handle_targets(torch.as_tensor(moved[None]), rest, hk, offset, parent)
    np.testing.assert_allclose(out[0].numpy(), want, atol=1e-12)


def test_gradients_match_finite_differences() -> None:
    rest, hk, offset, parent = _case()
    x = torch.as_tensor(rest + 0.3, dtype=torch.float64).requires_grad_(True)
    assert torch.autograd.gradcheck(lambda k: handle_targets(k, rest, hk, offset, parent), (x,))


def test_pip_gets_tip_handles_and_the_rest_solve_is_the_rest_mesh() -> None:
    clip = load(EXAMPLES / "pip.svg", size=128)
    mesh = build_mesh(clip)
    turning = (mesh.parents() >= 0).any(axis=1)
    assert turning.sum() >= 4  # the head and the hands and feet reach beyond their keypoints
    assert not (build_mesh(clip, MeshConfig(tip_handles=False)).parents() >= 0).any()
    solver = PoissonSolver(mesh)
    rest = solver.solve(solver.rest_jacobians(dtype=torch.float64)[None],
                        torch.as_tensor(clip.rig.keypoints, dtype=torch.float64)[None])
    np.testing.assert_allclose(rest[0].numpy(), mesh.vertices, atol=1e-6)


def test_a_tip_handle_lies_beyond_its_keypoint_along_the_bone() -> None:
    verts = np.array([[0.0, 0.0], [10.0, 0.0], [14.0, 0.5], [18.0, 0.0], [5.0, 6.0], [30.0, 0.0]])
    keypoints = np.array([[0.0, 0.0], [10.0, 0.0]])
    edges = np.array([[0, 1]])
    found = tip_handles(verts, keypoints, edges, [(1, (0,))])
    assert found == [(3, 1, (0, -1))]  # the farthest beyond the tip within 1.5 bones; not 5 (too far)
