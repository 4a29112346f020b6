"""The keypoint term of keyframes guidance: it reaches the MLP and pulls keypoints to key poses."""

from __future__ import annotations

import numpy as np
import torch

from flexiclip.guidance.keyframes import interpolate_poses, segments_for_keys
from flexiclip.guidance.keypoint_loss import keypoint_loss
from flexiclip.motion.trajectory_mlp import BezierTrajectoryMLP, TrajectoryConfig


def test_keypoint_loss_value_and_gradient_reach_the_mlp() -> None:
    torch.manual_seed(0)
    kp = torch.tensor([[40.0, 50.0], [80.0, 60.0], [60.0, 100.0]], dtype=torch.float64)
    model = BezierTrajectoryMLP(kp, 128, TrajectoryConfig(segments=3))
    traj = model.keypoint_trajectories(10)
    target = traj.detach() + torch.tensor([3.0, -4.0], dtype=torch.float64)
    loss = keypoint_loss(traj, target, 128)
    torch.testing.assert_close(loss, torch.tensor(25.0 / 64.0**2, dtype=torch.float64))
    loss.backward()
    for name, p in model.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, name


def test_key_poses_are_reached_by_the_term_alone() -> None:
    """Fitting a raise-and-wave (7 keys) with 6 segments gets within 0.5 px at the key frames."""
    torch.manual_seed(0)
    rest = np.array([[60.0, 60.0], [60.0, 80.0], [60.0, 100.0]])
    times = np.linspace(0, 1, 7)
    ang = np.radians([0, -110, -130, -90, -130, -90, 0])
    poses = np.stack([np.stack([rest[0], rest[0] + 20 * np.array([np.sin(-a), np.cos(a)]),
                                rest[0] + 40 * np.array([np.sin(-a), np.cos(a)])]) for a in ang])
    n = 25
    targets = torch.as_tensor(interpolate_poses(times, poses, n), dtype=torch.float32)
    k = segments_for_keys(times, n)
    assert k == 6
    model = BezierTrajectoryMLP(torch.as_tensor(rest, dtype=torch.float32), 128, TrajectoryConfig(segments=k))
    opt = torch.optim.Adam(model.parameters(), lr=0.005)
    first = None
    for _ in range(400):
        loss = keypoint_loss(model.keypoint_trajectories(n), targets, 128)
        first = loss.item() if first is None else first
        opt.zero_grad()
        loss.backward()
        opt.step()
    traj = model.keypoint_trajectories(n).detach().numpy()
    frames = np.round(times * (n - 1)).astype(int)
    err = np.linalg.norm(traj[frames] - poses, axis=-1).mean(axis=1)
    assert loss.item() < 0.01 * first
    assert err.max() < 0.5, err


def test_segments_for_keys() -> None:
    assert segments_for_keys(np.array([0.0, 1.0]), 24) == 1
    assert segments_for_keys(np.array([0.0, 0.5]), 24) == 2
    assert segments_for_keys(np.linspace(0, 1, 7), 24) == 6
    assert segments_for_keys(np.array([0.0, 0.1, 1.0]), 24) == 10
    assert segments_for_keys(np.linspace(0, 1, 50), 8) == 3  # at most (N - 1) // 2
