"""The keypoint term of keyframes guidance: it reaches the MLP and pulls keypoints to key poses."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from flexiclip.guidance.keyframes import interpolate_poses, key_frames, segments_for_keys, snap_key_times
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


def test_key_times_snap_to_their_frames_and_the_frame_shows_the_pose() -> None:
    """A key at t = 1/6 of 24 frames is frame 4: the interpolated pose there is the key pose."""
    rest = np.array([[60.0, 60.0], [60.0, 80.0]])
    times = np.linspace(0, 1, 7)
    poses = np.stack([rest + [[0.0, 0.0], [10.0 * np.sin(3 * t), -5.0 * k]] for k, t in enumerate(times)])
    n = 24
    frames = key_frames(times, n)
    assert frames.tolist() == [0, 4, 8, 12, 15, 19, 23]
    np.testing.assert_allclose(snap_key_times(times, n), frames / 23.0)
    inter = interpolate_poses(times, poses, n)
    np.testing.assert_allclose(inter[frames], poses, atol=1e-9)
    # unsnapped, frame 4 would be off the key (the motion of a sixth of a frame)
    from scipy.interpolate import CubicSpline
    unsnapped = CubicSpline(times, poses, axis=0, bc_type="clamped")(frames / 23.0)
    assert np.abs(unsnapped - poses).max() > 0.1


def test_keys_sharing_a_frame_are_not_snapped(caplog) -> None:
    times = np.array([0.0, 0.3, 0.4, 1.0])
    assert key_frames(times, 4).tolist() == [0, 1, 1, 3]
    with caplog.at_level("WARNING"):
        np.testing.assert_array_equal(snap_key_times(times, 4), times)
    assert "both fall on frame 1 of 4" in caplog.text


def test_frame_weights_of_the_keypoint_term() -> None:
    kp = torch.zeros(2, 3, 2)
    target = torch.zeros(2, 3, 2)
    target[1] += torch.tensor([4.0, 0.0])  # frame 1 is 4 px off
    plain = keypoint_loss(kp, target, 8)  # (4/4)² on one of two frames
    torch.testing.assert_close(plain, torch.tensor(0.5))
    torch.testing.assert_close(keypoint_loss(kp, target, 8, torch.tensor([1.0, 3.0])), torch.tensor(0.75))
    with pytest.raises(ValueError):
        keypoint_loss(kp, target, 8, torch.ones(3))


@pytest.mark.parametrize("segments,looping", [(1, False), (1, True), (3, False), (4, True)])
def test_sampling_matrix_is_the_trajectory_map(segments: int, looping: bool) -> None:
    torch.manual_seed(1)
    kp = torch.tensor([[40.0, 50.0], [80.0, 60.0]], dtype=torch.float64)
    model = BezierTrajectoryMLP(kp, 128, TrajectoryConfig(segments=segments, looping=looping, init_scale=1.0))
    a = model.sampling_matrix(13)
    expect = torch.einsum("nf,mfc->nmc", a, model.offsets()) + kp[None]
    torch.testing.assert_close(model.keypoint_trajectories(13), expect)


@pytest.mark.parametrize("segments,looping", [(1, False), (6, False), (6, True)])
def test_fit_to_is_the_weighted_least_squares_fit(segments: int, looping: bool) -> None:
    """After ``fit_to`` the curves are the least-squares fit: exact when the targets are a
    curve of the model, optimal (zero weighted gradient) otherwise; frame 0 stays the rest pose."""
    torch.manual_seed(0)
    kp = torch.tensor([[40.0, 50.0], [80.0, 60.0], [60.0, 100.0]], dtype=torch.float64)
    n = 25
    source = BezierTrajectoryMLP(kp, 128, TrajectoryConfig(segments=segments, looping=looping, init_scale=3.0))
    reachable = source.keypoint_trajectories(n).detach()
    model = BezierTrajectoryMLP(kp, 128, TrajectoryConfig(segments=segments, looping=looping))
    before = [p.detach().clone() for p in model.net[:-1].parameters()]
    fitted = model.fit_to(reachable)
    torch.testing.assert_close(fitted, reachable, atol=1e-9, rtol=0)
    torch.testing.assert_close(model.keypoint_trajectories(n), reachable, atol=1e-9, rtol=0)
    for b, p in zip(before, model.net[:-1].parameters()):  # only the last bias moved
        assert torch.equal(b, p)
    # an arbitrary target: the weighted residual is orthogonal to the curve space
    wild = reachable + torch.randn_like(reachable) * 5.0
    w = torch.rand(n, dtype=torch.float64) + 0.5
    fitted = model.fit_to(wild, w)
    assert torch.equal(fitted[0], kp)
    a = model.sampling_matrix(n)
    grad = torch.einsum("nf,n,nmc->mfc", a, w, fitted - wild)
    assert grad.abs().max() < 1e-8 * wild.abs().max()


def test_pinned_curves_pass_through_the_poses_and_gradients_still_flow() -> None:
    torch.manual_seed(0)
    kp = torch.tensor([[40.0, 50.0], [80.0, 60.0]], dtype=torch.float64)
    model = BezierTrajectoryMLP(kp, 128, TrajectoryConfig(segments=6))
    n, frames = 24, torch.tensor([0, 4, 8, 12, 15, 19, 23])
    poses = kp[None] + torch.randn(7, 2, 2, dtype=torch.float64) * 10.0
    poses[0] = kp
    assert model.pin(frames, poses, n) and model.pinned
    traj = model.keypoint_trajectories(n)
    torch.testing.assert_close(traj[frames], poses, atol=1e-9, rtol=0)
    # the in-betweens still depend on every parameter
    traj.square().sum().backward()
    for name, p in model.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, name
    # a warm start keeps the pins and fits the rest
    targets = kp[None] + torch.randn(n, 2, 2, dtype=torch.float64) * 3.0
    targets[frames] = poses
    fitted = model.fit_to(targets)
    torch.testing.assert_close(fitted[frames], poses, atol=1e-8, rtol=0)
    assert model.raw_offsets().abs().max() < 1e3  # no blow-up along the pinned directions
    # pins are not part of the state (checkpoints of pinned and unpinned runs load alike)
    assert "pin_projector" not in model.state_dict()


def test_pins_that_would_freeze_the_curve_are_refused() -> None:
    kp = torch.tensor([[40.0, 50.0]])
    model = BezierTrajectoryMLP(kp, 128, TrajectoryConfig(segments=1))  # 3 free points
    frames = torch.tensor([0, 4, 8, 12, 15, 19, 23])
    assert not model.pin(frames, kp[None].expand(7, 1, 2), 24)
    assert not model.pinned
