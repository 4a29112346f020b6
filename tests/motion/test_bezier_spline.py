"""Piecewise cubic Bézier trajectories: K = 1 is the first release, C¹ joints, looping closure."""

from __future__ import annotations

import re

import pytest
import torch

from flexiclip.errors import FlexiClipError
from flexiclip.motion.bezier import frame_times, sample_bezier
from flexiclip.motion.bezier_spline import free_point_count, sample_bezier_spline, spline_control_points
from flexiclip.motion.trajectory_mlp import BezierTrajectoryMLP, TrajectoryConfig


def _keypoints(m: int = 6) -> torch.Tensor:
    g = torch.Generator().manual_seed(3)
    return (30.0 + 190.0 * torch.rand(m, 2, generator=g)).to(torch.float64)


def _old_trajectories(model: BezierTrajectoryMLP, n: int) -> torch.Tensor:
    """The first release's forward: c_0 = keypoint, c_1..3 = keypoint + offsets, one cubic."""
    kp = model.keypoints[:, None, :]
    control = torch.cat((kp, kp + model.net(model.net_input).view(-1, 3, 2) * model.output_scale), dim=1)
    return sample_bezier(control, frame_times(n, model.config.looping, dtype=kp.dtype))


@pytest.mark.parametrize("looping", [False, True])
def test_one_segment_is_bit_identical_to_the_single_cubic(looping: bool) -> None:
    kp = _keypoints()
    torch.manual_seed(11)
    default = BezierTrajectoryMLP(kp, 256, TrajectoryConfig(looping=looping, init_scale=1.0))
    torch.manual_seed(11)
    one = BezierTrajectoryMLP(kp, 256, TrajectoryConfig(looping=looping, init_scale=1.0, segments=1))
    for a, b in zip(default.parameters(), one.parameters()):
        assert torch.equal(a, b)  # same seed, same parameters (same layer shapes)
    assert torch.equal(default.keypoint_trajectories(24), _old_trajectories(default, 24))
    assert torch.equal(one.keypoint_trajectories(24), _old_trajectories(default, 24))
    # the spline sampler on a single segment is the cubic sampler bit for bit
    u = torch.rand(17, dtype=torch.float64)
    assert torch.equal(sample_bezier_spline(default(), u), sample_bezier(default(), u))


@pytest.mark.parametrize("segments,looping", [(2, False), (5, False), (2, True), (6, True)])
def test_joints_are_c1_and_rest_pose_exact(segments: int, looping: bool) -> None:
    kp = _keypoints()
    torch.manual_seed(0)
    model = BezierTrajectoryMLP(kp, 256, TrajectoryConfig(looping=looping, init_scale=3.0, segments=segments))
    control = model()
    assert control.shape == (6, 3 * segments + 1, 2)
    assert torch.equal(control[:, 0], kp)
    h = 1e-5
    for k in range(1, segments):
        j = torch.tensor([k / segments - 2 * h, k / segments - h, k / segments, k / segments + h,
                          k / segments + 2 * h], dtype=torch.float64)
        p = sample_bezier_spline(control, j)
        # second-order one-sided differences (exact for the quadratic part of each cubic)
        left = (3 * p[2] - 4 * p[1] + p[0]) / (2 * h)
        right = (-3 * p[2] + 4 * p[3] - p[4]) / (2 * h)
        # continuous: the left side extrapolated to the joint lands on it (up to O(h²))
        assert (2 * p[1] - p[0] - p[2]).abs().max() < 1e-5
        torch.testing.assert_close(left, right, rtol=1e-4, atol=1e-3)  # C¹: same velocity both sides
    traj = model.keypoint_trajectories(25)
    assert torch.equal(traj[0], kp)
    if looping:
        assert not torch.equal(traj[-1], kp)  # one period: no duplicate of frame 0 at the seam ...
        assert torch.equal(sample_bezier_spline(control, torch.ones(1, dtype=torch.float64))[0], kp)  # ... u = 1 is it
        u = torch.tensor([0.0, h, 2 * h, 1.0 - 2 * h, 1.0 - h, 1.0], dtype=torch.float64)
        p = sample_bezier_spline(control, u)
        start = (-3 * p[0] + 4 * p[1] - p[2]) / (2 * h)
        end = (3 * p[5] - 4 * p[4] + p[3]) / (2 * h)
        torch.testing.assert_close(start, end, rtol=1e-4, atol=1e-3)  # ... C¹


def test_free_points_and_layout() -> None:
    assert [free_point_count(k, False) for k in (1, 2, 3)] == [3, 5, 7]
    assert [free_point_count(k, True) for k in (1, 2, 3)] == [3, 3, 5]
    free = torch.randn(2, 5, 2, dtype=torch.float64)
    c = spline_control_points(free, 2, False)
    torch.testing.assert_close(c[:, 4], 2 * c[:, 3] - c[:, 2])
    assert torch.equal(c[:, 0], torch.zeros(2, 2, dtype=torch.float64))
    with pytest.raises(ValueError):
        spline_control_points(free, 3, False)


def test_one_looping_segment_is_the_open_cubic() -> None:
    free = torch.randn(3, 3, 2, dtype=torch.float64)
    for looping in (False, True):  # no closure for K = 1: the cubic is played forward and back instead
        c = spline_control_points(free, 1, looping)
        assert c.shape == (3, 4, 2) and torch.equal(c[:, 1:], free) and torch.equal(c[:, 0], torch.zeros(3, 2).double())


def test_control_shapes_are_checked() -> None:
    u = torch.zeros(4, dtype=torch.float64)
    for shape in ((3, 1, 2), (3, 4, 3), (3, 4, 2, 5), (3, 5, 2), (3, 6, 2)):
        with pytest.raises(ValueError, match=r"shape \(M, 3K\+1, 2\), got " + re.escape(str(shape))):
            sample_bezier_spline(torch.zeros(shape, dtype=torch.float64), u)
    with pytest.raises(ValueError, match=r"expected free points of shape \(M, 7, 2\), got \(2, 5, 2\)"):
        spline_control_points(torch.zeros(2, 5, 2), 3, False)
    with pytest.raises(FlexiClipError, match="trajectory segments must be at least 1, got 0"):
        free_point_count(0, False)


def test_parameters_outside_the_unit_interval_extrapolate_the_end_segments() -> None:
    g = torch.Generator().manual_seed(5)
    control = torch.randn(2, 10, 2, generator=g, dtype=torch.float64)  # K = 3
    u = torch.tensor([-0.2, -0.05, 1.05, 1.3], dtype=torch.float64)
    out = sample_bezier_spline(control, u)
    torch.testing.assert_close(out[:2], sample_bezier(control[:, :4], 3 * u[:2]), rtol=0, atol=1e-12)
    torch.testing.assert_close(out[2:], sample_bezier(control[:, 6:], 3 * u[2:] - 2), rtol=0, atol=1e-12)


def test_samples_follow_the_control_dtype_and_device() -> None:
    g = torch.Generator().manual_seed(6)
    control = torch.randn(2, 7, 2, generator=g, dtype=torch.float64)
    u = torch.rand(13, generator=g)  # float32
    out = sample_bezier_spline(control, u)
    assert out.dtype == torch.float64 and torch.equal(out, sample_bezier_spline(control, u.double()))
    assert not torch.equal(out, sample_bezier_spline(control.float(), u).double())  # float32 would differ
    low = sample_bezier_spline(control.float(), u.double())
    assert low.dtype == torch.float32 and torch.equal(low, sample_bezier_spline(control.float(), u))
    # the meta device places without computing: a CPU tensor mixed in (u, the index offsets) fails
    meta = sample_bezier_spline(torch.zeros(2, 7, 2, device="meta"), torch.linspace(0.0, 1.0, 5))
    assert meta.shape == (5, 2, 2) and meta.device.type == "meta"


def test_gradient_reaches_every_layer_with_segments() -> None:
    torch.manual_seed(0)
    model = BezierTrajectoryMLP(_keypoints(), 128, TrajectoryConfig(segments=4))
    model.keypoint_trajectories(16).square().sum().backward()
    for name, p in model.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, name


def test_a_target_video_gets_segments_enough_for_an_out_and_back_motion(tmp_path) -> None:
    from flexiclip.train.components import trajectory_shape
    from flexiclip.train.config import RunConfig

    def segments(guidance: str, frames: int, explicit: int | None = None) -> int:
        cfg = RunConfig(clipart="x.svg", out=str(tmp_path), frames=frames, guidance=guidance)
        cfg.trajectory.segments = explicit
        return trajectory_shape(cfg, None)[0]

    assert [segments("target", n) for n in (2, 4, 8, 16, 24, 48)] == [1, 1, 1, 2, 3, 6]
    assert segments("target", 24, explicit=1) == 1 and segments("sds", 24) == 1  # explicit K, the paper's K = 1
    # what the default buys: the least-squares fit of an out-and-back move (a raise held
    # for a moment and lowered again, back at rest at the end) over 24 frames
    t = torch.linspace(0, 1, 24, dtype=torch.float64)
    target = torch.sin(torch.pi * t) ** 4  # 0 → 1 → 0, zero slope at both ends
    errors = {}
    for k in (1, segments("target", 24)):
        mlp = BezierTrajectoryMLP(torch.zeros(1, 2, dtype=torch.float64), 64, TrajectoryConfig(), segments=k).double()
        a = mlp.sampling_matrix(24)
        fit = a @ torch.linalg.lstsq(a, target[:, None]).solution
        errors[k] = float((fit[:, 0] - target).abs().max())
    # (measured: K = 1 is 0.31 off at worst and ends 0.31 below rest, K = 3 is 0.017 off)
    assert errors[3] < 0.05 < 0.15 < errors[1], errors
