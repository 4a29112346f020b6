"""The trajectory MLP against a float64 re-implementation of its documented maths, its config,
its checks and messages, its pins' rank rule, dtypes, and ``fit_to``'s weights."""

from __future__ import annotations

import re
from math import comb

import pytest
import torch
import torch.nn.functional as F

from flexiclip.errors import FlexiClipError
from flexiclip.motion.bezier_spline import free_point_count, spline_control_points
from flexiclip.motion.trajectory_mlp import BezierTrajectoryMLP, TrajectoryConfig

KP = torch.tensor([[40.0, 50.0], [80.0, 60.0], [61.0, 101.0]], dtype=torch.float64)


def _model(config: TrajectoryConfig, keypoints: torch.Tensor = KP, size: int = 128, seed: int = 0,
           segments: int | None = None) -> BezierTrajectoryMLP:
    torch.manual_seed(seed)
    return BezierTrajectoryMLP(keypoints, size, config, segments=segments)


def test_config_defaults_are_the_documented_ones() -> None:
    c = TrajectoryConfig()
    assert (c.hidden, c.num_layers, c.negative_slope, c.output_scale, c.init_scale, c.looping, c.segments) == (
        128, 4, 0.01, None, 0.05, False, None)


def _reference_offsets(model: BezierTrajectoryMLP, slope: float, scale: float) -> torch.Tensor:
    """The Notes' maths by hand: input ``flatten(2 c_init / size − 1)``, LeakyReLU between the
    linear layers, the last linear, ``(M, F, 2)`` times the output scale."""
    m = KP.shape[0]
    x = (2.0 * KP[:, None, :].expand(m, 4, 2) / model.size - 1.0).reshape(-1)
    linears = [layer for layer in model.net if isinstance(layer, torch.nn.Linear)]
    for i, layer in enumerate(linears):
        x = F.linear(x, layer.weight, layer.bias)
        if i < len(linears) - 1:
            x = F.leaky_relu(x, slope)
    return x.view(m, -1, 2) * scale


@pytest.mark.parametrize("num_layers", [2, 3, 4])
def test_one_cubic_is_the_networks_offsets_on_the_bernstein_basis(num_layers: int) -> None:
    config = TrajectoryConfig(hidden=8, num_layers=num_layers, negative_slope=0.2, init_scale=2.0)
    model = _model(config)
    linears = [layer for layer in model.net if isinstance(layer, torch.nn.Linear)]
    assert len(linears) == num_layers and isinstance(model.net[-1], torch.nn.Linear)
    assert [(lin.in_features, lin.out_features) for lin in linears] == (
        [(24, 8)] + [(8, 8)] * (num_layers - 2) + [(8, 18)])
    assert [layer.negative_slope for layer in model.net if isinstance(layer, torch.nn.LeakyReLU)] == [0.2] * (
        num_layers - 1)
    offsets = _reference_offsets(model, 0.2, 64.0)  # output scale: size / 2
    torch.testing.assert_close(model.raw_offsets(), offsets, rtol=1e-13, atol=1e-12)
    torch.testing.assert_close(model.offsets(), offsets, rtol=1e-13, atol=1e-12)
    control = model()
    assert control.shape == (3, 4, 2) and torch.equal(control[:, 0], KP)
    torch.testing.assert_close(control[:, 1:], KP[:, None] + offsets, rtol=1e-13, atol=1e-12)
    n = 7
    u = torch.arange(n, dtype=torch.float64) / (n - 1)
    basis = torch.stack([comb(3, j) * u**j * (1 - u) ** (3 - j) for j in range(4)], dim=1)  # (N, 4)
    expect = torch.einsum("nj,mjc->nmc", basis, control)
    torch.testing.assert_close(model.keypoint_trajectories(n), expect, rtol=1e-13, atol=1e-11)
    torch.testing.assert_close(model.sampling_matrix(n), basis[:, 1:], rtol=1e-13, atol=1e-14)


def test_the_output_scale_and_the_input_are_as_documented() -> None:
    model = _model(TrajectoryConfig(hidden=8, output_scale=7.0, init_scale=1.0))
    assert model.output_scale == 7.0
    torch.testing.assert_close(model.raw_offsets(), _reference_offsets(model, 0.01, 7.0), rtol=1e-13, atol=1e-13)
    expect = (2.0 * KP.repeat_interleave(4, dim=0) / 128 - 1.0).reshape(-1)  # c_0..c_3 of keypoint 0 first
    assert torch.equal(model.net_input, expect) and model.net_input.shape == (24,)
    assert _model(TrajectoryConfig(hidden=8), size=300).output_scale == 150.0


def test_init_scale_scales_only_the_last_layer_of_the_default_init() -> None:
    plain = _model(TrajectoryConfig(hidden=8, init_scale=1.0), seed=3)
    small = _model(TrajectoryConfig(hidden=8), seed=3)  # 0.05 by default
    for a, b in zip(plain.net[:-1].parameters(), small.net[:-1].parameters()):
        assert torch.equal(a, b)
    torch.testing.assert_close(small.net[-1].weight, 0.05 * plain.net[-1].weight, rtol=1e-15, atol=0)
    torch.testing.assert_close(small.net[-1].bias, 0.05 * plain.net[-1].bias, rtol=1e-15, atol=0)


def test_segments_come_from_the_argument_then_the_config_then_one() -> None:
    assert _model(TrajectoryConfig(hidden=8)).segments == 1
    assert _model(TrajectoryConfig(hidden=8, segments=3)).segments == 3
    model = _model(TrajectoryConfig(hidden=8, segments=3), segments=2)
    assert model.segments == 2 and model.num_free == free_point_count(2, False)
    assert model().shape == (3, 7, 2) and model.net[-1].out_features == 2 * model.num_free * 3
    looping = _model(TrajectoryConfig(hidden=8, segments=3, looping=True))
    assert looping.num_free == free_point_count(3, True)


def test_the_module_takes_the_keypoints_dtype_and_a_copy_of_them() -> None:
    kp32 = KP.float().requires_grad_(True)
    model = _model(TrajectoryConfig(hidden=8), keypoints=kp32)
    assert all(p.dtype == torch.float32 for p in model.parameters())
    assert model.keypoints.dtype == model.net_input.dtype == torch.float32
    assert not model.keypoints.requires_grad
    with torch.no_grad():
        kp32 += 5.0
    assert torch.equal(model.keypoints, KP.float())
    assert model.keypoint_trajectories(5).dtype == model.sampling_matrix(5).dtype == torch.float32


def test_bad_shapes_sizes_and_depths_are_refused_with_their_message() -> None:
    config = TrajectoryConfig(hidden=8)
    for shape in [(3,), (3, 3), (0, 2), (2, 2, 2)]:
        message = f"keypoints must have shape (M, 2) with M >= 1, got {shape}"
        with pytest.raises(FlexiClipError, match=re.escape(message)):
            BezierTrajectoryMLP(torch.zeros(shape), 128, config)
    for size in (0, -4):
        with pytest.raises(FlexiClipError, match=re.escape(f"canvas size must be positive, got {size}")):
            BezierTrajectoryMLP(KP, size, config)
    with pytest.raises(FlexiClipError, match=re.escape("trajectory MLP needs at least 2 layers, got 1")):
        BezierTrajectoryMLP(KP, 128, TrajectoryConfig(hidden=8, num_layers=1))
    BezierTrajectoryMLP(KP[:1], 1, TrajectoryConfig(hidden=8, num_layers=2))  # the smallest valid ones
    model = _model(config)
    with pytest.raises(FlexiClipError, match=re.escape("pinned poses must be (2, 3, 2), got (2, 2, 2)")):
        model.pin(torch.tensor([1, 2]), torch.zeros(2, 2, 2, dtype=torch.float64), 8)
    for bad in [(5, 2, 2), (5, 3, 3), (0, 3, 2)]:
        with pytest.raises(FlexiClipError, match=re.escape(f"targets must be (N, 3, 2), got {bad}")):
            model.fit_to(torch.zeros(bad, dtype=torch.float64))


def test_pins_are_applied_exactly_while_the_curve_keeps_a_free_direction() -> None:
    model = _model(TrajectoryConfig(hidden=8))  # one cubic: 3 free points
    assert not model.pinned and model.pin_projector is None
    assert not model.pin(torch.zeros(0, dtype=torch.long), torch.zeros(0, 3, 2, dtype=torch.float64), 8)
    poses = KP[None] + torch.tensor([[[3.0, -2.0]], [[-4.0, 6.0]], [[1.0, 1.0]]], dtype=torch.float64)
    assert not model.pin(torch.tensor([2, 4, 7]), poses, 8)  # rank 3 = F: no freedom left, refused
    assert not model.pinned
    raw = model.raw_offsets().detach()
    assert model.pin(torch.tensor([2, 4]), poses[:2], 8) and model.pinned  # rank 2 < 3
    torch.testing.assert_close(model.keypoint_trajectories(8)[[2, 4]], poses[:2], rtol=0, atol=1e-12)
    # the pinned offsets are the projection of the raw ones: x ↦ (I − A⁺A) x + A⁺ (p − p_0)
    a = model.sampling_matrix(8)[[2, 4]]
    a_plus = torch.linalg.pinv(a)
    expect = torch.einsum("gf,mfc->mgc", torch.eye(3, dtype=torch.float64) - a_plus @ a, raw) + torch.einsum(
        "fp,pmc->mfc", a_plus, poses[:2] - KP[None])
    torch.testing.assert_close(model.offsets(), expect, rtol=1e-10, atol=1e-10)
    assert torch.equal(model.raw_offsets(), raw)  # the network itself is untouched


def test_float32_pins_are_float32_and_reached() -> None:
    model = _model(TrajectoryConfig(hidden=8, segments=4), keypoints=KP.float())
    poses = KP.float()[None] + torch.tensor([[[3.0, -2.0]], [[-4.0, 6.0]]])
    assert model.pin(torch.tensor([5, 11]), poses, 16)
    assert model.pin_projector is not None and model.pin_offset is not None
    assert model.pin_projector.dtype == model.pin_offset.dtype == torch.float32
    torch.testing.assert_close(model.keypoint_trajectories(16)[[5, 11]], poses, rtol=0, atol=1e-4)


def test_fit_to_weights_default_to_one_and_negative_ones_count_as_zero() -> None:
    n = 9
    target = KP[None] + torch.randn(n, 3, 2, dtype=torch.float64, generator=torch.Generator().manual_seed(5)) * 4.0
    fits = {}
    for name, w in {"none": None, "ones": torch.ones(n), "zeroed": torch.tensor([1.0] * 6 + [0.0] * 3),
                    "negative": torch.tensor([1.0] * 6 + [-2.0] * 3)}.items():
        model = _model(TrajectoryConfig(hidden=8))
        fits[name] = model.fit_to(target, None if w is None else w.double())
        torch.testing.assert_close(model.keypoint_trajectories(n), fits[name], rtol=0, atol=0)
    torch.testing.assert_close(fits["none"], fits["ones"], rtol=0, atol=1e-10)
    torch.testing.assert_close(fits["negative"], fits["zeroed"], rtol=0, atol=1e-10)
    assert float((fits["zeroed"] - fits["ones"]).abs().max()) > 1e-3  # the weights do matter


def test_fit_to_a_float32_model_reaches_a_reachable_target() -> None:
    source = _model(TrajectoryConfig(hidden=8, init_scale=3.0), keypoints=KP.float(), seed=1)
    target = source.keypoint_trajectories(6).detach()
    model = _model(TrajectoryConfig(hidden=8), keypoints=KP.float(), seed=2)
    fitted = model.fit_to(target)
    assert fitted.dtype == torch.float32
    torch.testing.assert_close(fitted, target, rtol=0, atol=1e-3)


@pytest.mark.parametrize("segments,looping", [(2, False), (3, True), (4, False)])
def test_spline_control_points_are_the_keypoint_plus_the_splines_offsets(segments: int, looping: bool) -> None:
    model = _model(TrajectoryConfig(hidden=8, init_scale=2.0, looping=looping), segments=segments)
    offsets = model.offsets()
    expect = KP[:, None] + spline_control_points(offsets, segments, looping)
    torch.testing.assert_close(model(), expect, rtol=0, atol=0)
    torch.testing.assert_close(model()[:, 1:4], KP[:, None] + offsets[:, :3], rtol=0, atol=0)  # the free c_1..c_3


@pytest.mark.parametrize("segments", [1, 3])
def test_the_module_lives_on_the_keypoints_device(segments: int) -> None:
    # meta tensors place without computing, and a CPU tensor mixed in fails: a stand-in for CUDA
    model = _model(TrajectoryConfig(hidden=8), keypoints=torch.zeros(3, 2, dtype=torch.float64, device="meta"),
                   segments=segments)
    assert {p.device.type for p in model.parameters()} == {"meta"}
    assert model.keypoint_trajectories(5).device.type == "meta"
    assert model.sampling_matrix(5).device.type == "meta"


@pytest.mark.parametrize("segments", [1, 3])
def test_the_sampling_matrix_has_the_keypoints_dtype_even_in_half_precision(segments: int) -> None:
    model = _model(TrajectoryConfig(hidden=8), keypoints=KP.half(), segments=segments)
    assert model.sampling_matrix(5).dtype == model.keypoint_trajectories(5).dtype == torch.float16


def test_pins_are_not_saved_in_the_state() -> None:
    model = _model(TrajectoryConfig(hidden=8, segments=4))
    assert model.pin(torch.tensor([5, 11]), KP[None].expand(2, 3, 2), 16)
    state = model.state_dict()
    assert "pin_projector" not in state and "pin_offset" not in state
    assert {"keypoints", "net_input"} <= set(state)
