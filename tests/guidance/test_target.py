"""Analytic Gaussian target guidance and target-video loading."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
import torch

from flexiclip.errors import InputError
from flexiclip.guidance.base import Guidance, NoiseDraw
from flexiclip.guidance.target import TargetConfig, TargetGuidance, load_target_video


def _videos(seed: int = 0, shape: tuple[int, ...] = (4, 3, 8, 8)) -> tuple[torch.Tensor, torch.Tensor]:
    generator = torch.Generator().manual_seed(seed)
    return torch.rand(shape, generator=generator, dtype=torch.float64), torch.rand(
        shape, generator=generator, dtype=torch.float64
    )


def test_blur_pyramid_pulls_a_shape_towards_a_target_it_does_not_overlap() -> None:
    """Plain pixel error gives no gradient on the position of a disjoint blob; the pyramid does."""
    yy, xx = torch.meshgrid(torch.arange(64.0), torch.arange(64.0), indexing="ij")
    shift = torch.zeros((), requires_grad=True)

    def blob(cx: torch.Tensor) -> torch.Tensor:  # soft white-background disc, differentiable in cx
        d = ((xx - cx) ** 2 + (yy - 32.0) ** 2 + 1e-6).sqrt()
        return (1.0 - torch.sigmoid(8.0 - d)).expand(1, 3, 64, 64)

    target = blob(torch.tensor(48.0)).detach()
    plain = TargetGuidance(target, TargetConfig(pyramid=(1,)))
    (g_plain,) = torch.autograd.grad(plain(blob(16.0 + shift)).losses["sds"], shift)
    pyramid = TargetGuidance(target, TargetConfig(pyramid=(1, 16, 64)))
    (g_pyr,) = torch.autograd.grad(pyramid(blob(16.0 + shift)).losses["sds"], shift)
    assert abs(float(g_plain)) < 1e-6
    assert float(g_pyr) < -1e-4  # descending moves the blob right, towards the target
    torch.testing.assert_close(pyramid(target).losses["sds"], torch.zeros(()))


def test_sds_gradient_is_the_negative_score() -> None:
    target, video = _videos()
    sigma = 0.2
    guide = TargetGuidance(target, TargetConfig(sigma=sigma, pyramid=(1,)))
    assert isinstance(guide, Guidance)
    video.requires_grad_(True)
    out = guide(video)
    assert set(out.losses) == {"sds"}
    (grad,) = torch.autograd.grad(out.losses["sds"], video)
    torch.testing.assert_close(grad, (video - target) / sigma**2 / video.numel())
    zero = NoiseDraw(torch.zeros((), dtype=torch.float64), torch.zeros_like(video), torch.ones(()))
    torch.testing.assert_close(grad, -guide.score(video, zero) / video.numel())
    summed = TargetGuidance(target, TargetConfig(sigma=sigma, reduction="sum", pyramid=(1,)))
    (grad_sum,) = torch.autograd.grad(summed(video).losses["sds"], video)
    torch.testing.assert_close(grad_sum, (video - target) / sigma**2)


def test_gradient_descent_on_sds_converges_to_the_target() -> None:
    target, start = _videos(seed=1)
    guide = TargetGuidance(target, TargetConfig(sigma=0.1))
    video = start.clone().requires_grad_(True)
    optimiser = torch.optim.Adam([video], lr=0.05)
    errors = []
    for _ in range(300):
        optimiser.zero_grad()
        out = guide(video)
        out.losses["sds"].backward()
        optimiser.step()
        errors.append(out.logs["target_mse"])
    assert errors[-1] < 1e-4 * errors[0]
    torch.testing.assert_close(video.detach(), target, atol=2e-3, rtol=0)


def test_flow_score_is_zero_for_identical_videos_and_exact_otherwise() -> None:
    target, video = _videos(seed=2)
    reference = _videos(seed=3)[0]
    config = TargetConfig(sigma=0.1)
    guide = TargetGuidance(target, config)
    draw = guide.draw_noise(video, torch.Generator().manual_seed(0))
    video.requires_grad_(True)
    same = guide(video, reference=video.detach().clone(), draw=draw)
    assert same.losses["flow_score"].item() == 0.0
    (grad,) = torch.autograd.grad(same.losses["flow_score"], video)
    assert torch.count_nonzero(grad) == 0
    other = guide(video, reference=reference, draw=draw)
    variance = config.sigma**2 + draw.timestep**2
    expected = draw.timestep**2 * (video - reference).square().sum() / variance**2 / video.numel()
    torch.testing.assert_close(other.losses["flow_score"], expected)
    assert other.logs["flow_score"] > 0
    # exact gradient, checked against finite differences
    small_target, small = _videos(seed=4, shape=(2, 3, 3, 3))
    small_ref = _videos(seed=5, shape=(2, 3, 3, 3))[0]
    small_guide = TargetGuidance(small_target, config)
    small_draw = small_guide.draw_noise(small, torch.Generator().manual_seed(1))
    small.requires_grad_(True)
    assert torch.autograd.gradcheck(
        lambda x: small_guide(x, reference=small_ref, draw=small_draw).losses["flow_score"], (small,)
    )


def test_draws_are_reproducible_and_in_range() -> None:
    target, video = _videos()
    guide = TargetGuidance(target, TargetConfig(noise_min=0.1, noise_max=0.3))
    a = guide.draw_noise(video, torch.Generator().manual_seed(5))
    b = guide.draw_noise(video, torch.Generator().manual_seed(5))
    c = guide.draw_noise(video, torch.Generator().manual_seed(6))
    assert torch.equal(a.noise, b.noise) and torch.equal(a.timestep, b.timestep)
    assert not torch.equal(a.noise, c.noise)
    assert 0.1 <= float(a.timestep) <= 0.3 and a.noise.shape == video.shape


def test_shape_mismatch_is_an_input_error() -> None:
    target, _ = _videos()
    with pytest.raises(InputError, match="--frames"):
        TargetGuidance(target)(torch.rand(5, 3, 8, 8, dtype=torch.float64))


COLOURS = [(255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 0), (0, 0, 0)]


def test_load_gif_resamples_space_and_time(tmp_path: Path) -> None:
    frames = np.stack([np.full((40, 60, 3), colour, dtype=np.uint8) for colour in COLOURS])
    path = tmp_path / "clip.gif"
    iio.imwrite(path, frames, duration=100, loop=0)
    video = load_target_video(path, size=32, num_frames=9)
    assert video.shape == (9, 3, 32, 32) and video.dtype == torch.float32
    assert video.min() >= 0 and video.max() <= 1
    # nearest source frame for output i: floor(i * 4 / 8 + 0.5)
    for i, source in enumerate([0, 1, 1, 2, 2, 3, 3, 4, 4]):
        centre = video[i, :, 16, 16]
        torch.testing.assert_close(centre, torch.tensor(COLOURS[source], dtype=torch.float32) / 255, atol=0.02, rtol=0)
    # letterboxed: a 40×60 clip on a 60² white square leaves white bands top and bottom
    assert torch.allclose(video[:, :, 0, :], torch.ones(()), atol=1e-3)
    assert torch.allclose(video[:, :, -1, :], torch.ones(()), atol=1e-3)


def test_load_png_folder_in_natural_order_with_alpha_on_white(tmp_path: Path) -> None:
    for index in range(1, 12):
        rgba = np.zeros((16, 16, 4), dtype=np.uint8)
        rgba[..., 0] = index * 20
        rgba[..., 3] = 255
        rgba[:4, :4, 3] = 0  # transparent corner
        iio.imwrite(tmp_path / f"frame_{index}.png", rgba)
    video = load_target_video(tmp_path, size=16, num_frames=11)
    assert video.shape == (11, 3, 16, 16)
    reds = (video[:, 0, 8, 8] * 255).round()
    assert reds.tolist() == [float(20 * i) for i in range(1, 12)]
    assert torch.equal(video[:, :, 0, 0], torch.ones(11, 3))


def test_load_mp4(tmp_path: Path) -> None:
    path = tmp_path / "clip.mp4"
    iio.imwrite(path, np.full((6, 32, 32, 3), 128, dtype=np.uint8), fps=10)
    video = load_target_video(path, size=16, num_frames=3)
    assert video.shape == (3, 3, 16, 16)
    assert torch.allclose(video, torch.full_like(video, 128 / 255), atol=0.03)


def test_bad_target_paths_raise_one_line_input_errors(tmp_path: Path) -> None:
    not_video = tmp_path / "notes.txt"
    not_video.write_text("hello")
    broken = tmp_path / "broken.gif"
    broken.write_text("not a gif")
    empty = tmp_path / "empty"
    empty.mkdir()
    for path in (tmp_path / "missing.gif", not_video, broken, empty):
        with pytest.raises(InputError) as info:
            load_target_video(path, size=16, num_frames=4)
        assert "\n" not in str(info.value) and str(path) in str(info.value)
