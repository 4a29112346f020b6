"""Cubic Bézier trajectories and the trajectory MLP (spatial posing)."""

from __future__ import annotations

import pytest
import torch

from flexiclip.errors import FlexiClipError
from flexiclip.motion.bezier import bezier_basis, frame_times, sample_bezier
from flexiclip.motion.trajectory_mlp import BezierTrajectoryMLP, TrajectoryConfig


def _keypoints(m: int = 7, seed: int = 0, dtype: torch.dtype = torch.float64) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return (28.0 + 200.0 * torch.rand(m, 2, generator=g)).to(dtype)


def test_basis_partition_of_unity_and_exact_endpoints() -> None:
    u = torch.linspace(0.0, 1.0, 101, dtype=torch.float64)
    b = bezier_basis(u)
    assert b.shape == (101, 4)
    torch.testing.assert_close(b.sum(dim=1), torch.ones(101, dtype=torch.float64), rtol=0, atol=1e-15)
    assert (b >= 0).all()
    assert torch.equal(b[0], torch.tensor([1.0, 0.0, 0.0, 0.0], dtype=torch.float64))
    assert torch.equal(b[-1], torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=torch.float64))
    # Bernstein coefficients at u = 1/2: (1, 3, 3, 1) / 8.
    half = bezier_basis(torch.tensor([0.5], dtype=torch.float64))[0]
    torch.testing.assert_close(half, torch.tensor([1.0, 3.0, 3.0, 1.0], dtype=torch.float64) / 8)


def test_sample_bezier_matches_de_casteljau() -> None:
    g = torch.Generator().manual_seed(1)
    control = torch.randn(5, 4, 2, generator=g, dtype=torch.float64) * 50
    u = torch.rand(9, generator=g, dtype=torch.float64)
    out = sample_bezier(control, u)
    assert out.shape == (9, 5, 2)
    # De Casteljau: repeated linear interpolation.
    pts = control[None].expand(9, 5, 4, 2)
    w = u[:, None, None, None]
    while pts.shape[2] > 1:
        pts = (1 - w) * pts[:, :, :-1] + w * pts[:, :, 1:]
    torch.testing.assert_close(out, pts[:, :, 0], rtol=0, atol=1e-11)
    ends = sample_bezier(control, torch.tensor([0.0, 1.0], dtype=torch.float64))
    assert torch.equal(ends[0], control[:, 0])
    assert torch.equal(ends[1], control[:, 3])


def test_frame_times_linear_and_looping() -> None:
    u = frame_times(24, dtype=torch.float64)
    torch.testing.assert_close(u, torch.arange(24, dtype=torch.float64) / 23)
    assert u[0] == 0 and u[-1] == 1
    for n in (2, 5, 24):
        loop = frame_times(n, looping=True, dtype=torch.float64)
        # one period: frame N (not written) would be frame 0, so the last frame is not the rest pose
        assert loop[0] == 0 and loop[-1] > 0
        torch.testing.assert_close(loop[1:], loop[1:].flip(0))  # u_t = u_{N-t}: symmetric about the seam
        assert (loop >= 0).all() and (loop <= 1).all()
    even = frame_times(4, looping=True, dtype=torch.float64)
    torch.testing.assert_close(even, torch.tensor([0.0, 0.5, 1.0, 0.5], dtype=torch.float64))
    # forward half increases, backward half decreases
    loop24 = frame_times(24, looping=True, dtype=torch.float64)
    assert loop24[12] == 1
    assert (loop24[1:13] > loop24[:12]).all() and (loop24[13:] < loop24[12:-1]).all()
    assert torch.equal(frame_times(1), torch.zeros(1))
    with pytest.raises(FlexiClipError):
        frame_times(0)


def test_frame_times_are_computed_in_float64_then_cast() -> None:
    for n, looping in ((24, False), (7, True), (1, False), (1, True)):
        t = torch.arange(n, dtype=torch.float64)
        want = t / (n - 1) if n > 1 and not looping else 1.0 - (1.0 - 2.0 * t / n).abs() if n > 1 else t
        u = frame_times(n, looping=looping, dtype=torch.float64)
        assert u.dtype == torch.float64 and torch.equal(u, want)  # bit for bit: float64 all the way
        assert frame_times(n, looping=looping).dtype == torch.get_default_dtype()
        assert torch.equal(frame_times(n, looping=looping, dtype=torch.float32), want.float())
    previous = torch.get_default_dtype()
    torch.set_default_dtype(torch.float64)
    try:
        assert frame_times(5).dtype == torch.float64 and frame_times(1).dtype == torch.float64
    finally:
        torch.set_default_dtype(previous)


def test_frame_times_and_samples_follow_the_device() -> None:
    # the meta device computes no values, but places every tensor: a CPU tensor mixed in fails
    for n in (1, 5):
        assert frame_times(n, device="meta").device.type == "meta"
        assert frame_times(n, looping=True, dtype=torch.float64, device="meta").device.type == "meta"
    control = torch.zeros(3, 4, 2, dtype=torch.float64, device="meta")
    out = sample_bezier(control, torch.linspace(0.0, 1.0, 5))  # u on the CPU: moved to control's device
    assert out.shape == (5, 3, 2) and out.device.type == "meta" and out.dtype == torch.float64


def test_sample_bezier_casts_u_to_the_control_dtype() -> None:
    g = torch.Generator().manual_seed(2)
    control = torch.randn(4, 4, 2, generator=g, dtype=torch.float64) * 50
    u = torch.rand(11, generator=g)  # float32
    out = sample_bezier(control, u)
    assert out.dtype == torch.float64
    assert torch.equal(out, sample_bezier(control, u.double()))  # the basis evaluated in float64
    assert not torch.equal(bezier_basis(u).double(), bezier_basis(u.double()))  # (which differs from float32's)
    low = sample_bezier(control.float(), u.double())
    assert low.dtype == torch.float32 and torch.equal(low, sample_bezier(control.float(), u))


def test_error_messages_name_the_shape_or_count() -> None:
    with pytest.raises(ValueError, match=r"bezier_basis expects u of shape \(N,\), got \(2, 3\)"):
        bezier_basis(torch.zeros(2, 3))
    with pytest.raises(ValueError, match=r"shape \(M, 4, 2\), got \(3, 3, 2\)"):
        sample_bezier(torch.zeros(3, 3, 2), torch.zeros(4))
    with pytest.raises(FlexiClipError, match="num_frames must be at least 1, got -2"):
        frame_times(-2)


def test_trajectory_starts_at_keypoints_exactly_and_moves_a_little() -> None:
    torch.manual_seed(0)
    kp = _keypoints()
    model = BezierTrajectoryMLP(kp, 256, TrajectoryConfig())
    control = model()
    assert control.shape == (7, 4, 2)
    assert torch.equal(control[:, 0], kp)
    traj = model.keypoint_trajectories(24)
    assert traj.shape == (24, 7, 2)
    assert torch.equal(traj[0], kp)
    motion = (traj - kp).norm(dim=-1)
    # rest pose plus a small, non-zero motion (about a pixel or less at 256 px)
    assert motion.max() < 3.0
    assert motion[1:].min() > 0.0


def test_trajectory_looping_returns_to_start() -> None:
    torch.manual_seed(0)
    kp = _keypoints()
    model = BezierTrajectoryMLP(kp, 256, TrajectoryConfig(looping=True, init_scale=1.0))
    traj = model.keypoint_trajectories(8)
    assert torch.equal(traj[0], kp)
    assert (traj[-1] - kp).abs().max() > 1e-3  # frame N − 1 is not frame 0 again: no hold at the seam
    torch.testing.assert_close(traj[1:], traj[1:].flip(0))  # symmetric about the seam (frame N = frame 0)
    assert (traj[4] - kp).abs().max() > 1.0  # it does go somewhere in between


def test_every_trajectory_parameter_gets_a_gradient() -> None:
    torch.manual_seed(0)
    model = BezierTrajectoryMLP(_keypoints(), 256, TrajectoryConfig(hidden=32))
    target = torch.randn(24, 7, 2, dtype=torch.float64)
    (model.keypoint_trajectories(24) * target).sum().backward()
    for name, p in model.named_parameters():
        assert p.grad is not None, name
        assert torch.isfinite(p.grad).all(), name
        assert p.grad.abs().max() > 0, name
    assert sum(1 for m in model.net if isinstance(m, torch.nn.Linear)) == 4


def test_trajectory_fits_a_target_end_point() -> None:
    torch.manual_seed(0)
    kp = _keypoints(m=4)
    model = BezierTrajectoryMLP(kp, 256, TrajectoryConfig(hidden=32))
    goal = kp + torch.tensor([20.0, -10.0], dtype=torch.float64)
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    losses = []
    for _ in range(60):
        opt.zero_grad()
        loss = (model.keypoint_trajectories(8)[-1] - goal).square().mean()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert losses[-1] < 0.05 * losses[0]


def test_bad_inputs_raise() -> None:
    with pytest.raises(FlexiClipError):
        BezierTrajectoryMLP(torch.zeros(3), 256, TrajectoryConfig())
    with pytest.raises(FlexiClipError):
        BezierTrajectoryMLP(torch.zeros(3, 2), 0, TrajectoryConfig())
    with pytest.raises(ValueError):
        sample_bezier(torch.zeros(3, 3, 2), torch.zeros(4))
