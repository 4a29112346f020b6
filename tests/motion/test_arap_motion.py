"""The ARAP baseline motion (its output fields) and the bone-length loss (value, gradient, edge cases)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from flexiclip.deform.arap import ARAPDeformer
from flexiclip.motion.arap_motion import ArapMotion, bone_length_loss
from flexiclip.motion.trajectory_mlp import BezierTrajectoryMLP, TrajectoryConfig

from tests._support.meshes import ellipse_mesh

SIZE = 256


MESH = ellipse_mesh(16, 100, 70, (0.2, 0.8), 4, 800.0, seed=1)


def _motion(num_frames: int) -> ArapMotion:
    mesh = MESH
    torch.manual_seed(0)
    keypoints = torch.tensor(mesh.vertices)[torch.tensor(mesh.keypoint_ids)]
    # a large last layer so that the frames really move (the default init moves ~1 px)
    trajectory = BezierTrajectoryMLP(keypoints, SIZE, TrajectoryConfig(hidden=16, init_scale=3.0))
    return ArapMotion(trajectory, ARAPDeformer(mesh, backend="scipy"), num_frames)


def test_arap_motion_outputs_the_trajectory_and_its_deformed_mesh() -> None:
    motion = _motion(5)
    out = motion()
    expected_keypoints = motion.trajectory.keypoint_trajectories(5)
    assert out.keypoints.shape == (5, 4, 2)
    torch.testing.assert_close(out.keypoints, expected_keypoints, rtol=0, atol=0)
    expected_vertices = motion.deformer(expected_keypoints)
    assert out.vertices.shape == expected_vertices.shape == (5, len(MESH.vertices), 2)
    torch.testing.assert_close(out.vertices, expected_vertices, rtol=0, atol=0)
    torch.testing.assert_close(out.vertices_spatial, expected_vertices, rtol=0, atol=0)
    assert out.jac_spatial is None and out.jac_temporal is None and out.jacobians is None
    assert float((out.keypoints[-1] - out.keypoints[0]).detach().abs().max()) > 1.0  # a real motion, not the rest
    other = ArapMotion(motion.trajectory, motion.deformer, 3)()
    assert other.keypoints.shape[0] == other.vertices.shape[0] == 3


def _reference_loss(keypoints: np.ndarray, edges: np.ndarray) -> float:
    lengths = np.linalg.norm(keypoints[:, edges[:, 0]] - keypoints[:, edges[:, 1]], axis=-1)  # (N, E)
    rest = np.maximum(lengths[0], 1e-6)
    return float(np.mean(((lengths - rest) / rest) ** 2))


def test_bone_length_loss_matches_a_float64_reference() -> None:
    rng = np.random.default_rng(3)
    keypoints = rng.normal(0, 20, (4, 5, 2))
    edges = np.array([[0, 1], [1, 2], [3, 1], [4, 2]])
    loss = bone_length_loss(torch.tensor(keypoints), torch.tensor(edges))
    assert loss.ndim == 0 and loss.dtype == torch.float64
    assert float(loss) == pytest.approx(_reference_loss(keypoints, edges), rel=1e-12)
    # frame 0 is the reference: a rigid motion of every frame keeps every length, the loss is 0
    angle = 0.7
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    moved = np.stack([keypoints[0] @ rot.T + [5.0 * t, -3.0] for t in range(4)])
    assert float(bone_length_loss(torch.tensor(moved), torch.tensor(edges))) == pytest.approx(0.0, abs=1e-24)


def test_a_zero_length_rest_bone_is_divided_by_the_floor() -> None:
    keypoints = torch.tensor([[[0.0, 0.0], [0.0, 0.0]], [[3e-6, 0.0], [0.0, 0.0]]], dtype=torch.float64)
    loss = bone_length_loss(keypoints, torch.tensor([[0, 1]]))
    assert torch.isfinite(loss)
    # frame 0: (0 − 1e-6) / 1e-6 = −1; frame 1: (3e-6 − 1e-6) / 1e-6 = 2; their squares averaged
    assert float(loss) == pytest.approx((1.0 + 4.0) / 2, rel=1e-9)


def test_bone_length_loss_gradient_treats_the_rest_lengths_as_constant() -> None:
    rng = np.random.default_rng(4)
    start = rng.normal(0, 10, (3, 4, 2))
    edges = torch.tensor([[0, 1], [2, 1], [3, 0]])
    keypoints = torch.tensor(start, requires_grad=True)
    bone_length_loss(keypoints, edges).backward()
    assert keypoints.grad is not None
    # finite differences of the loss with frame 0's lengths held fixed at the start's
    rest = np.linalg.norm(start[0, [0, 2, 3]] - start[0, [1, 1, 0]], axis=-1)

    def held(x: np.ndarray) -> float:
        lengths = np.linalg.norm(x[:, [0, 2, 3]] - x[:, [1, 1, 0]], axis=-1)
        return float(np.mean(((lengths - rest) / rest) ** 2))

    numeric = np.zeros_like(start)
    for idx in np.ndindex(start.shape):
        step = np.zeros_like(start)
        step[idx] = 1e-6
        numeric[idx] = (held(start + step) - held(start - step)) / 2e-6
    np.testing.assert_allclose(keypoints.grad.numpy(), numeric, rtol=1e-6, atol=1e-9)
    assert float(keypoints.grad[1:].abs().max()) > 1e-3  # the moving frames do pull


def test_no_bones_give_zero_with_a_graph() -> None:
    keypoints = torch.ones(3, 2, 2, dtype=torch.float64, requires_grad=True)
    loss = bone_length_loss(keypoints, torch.zeros(0, 2, dtype=torch.int64))
    assert float(loss.detach()) == 0.0 and loss.ndim == 0
    loss.backward()
    assert keypoints.grad is not None and float(keypoints.grad.abs().max()) == 0.0
