"""Perspective + resized-crop augmentation shared across frames."""

from __future__ import annotations

import torch

from flexiclip.guidance.augment import (
    AugmentConfig,
    augment_video,
    homography_from_points,
    sample_augment_params,
)


def _frame(size: int = 32, dtype: torch.dtype = torch.float32) -> torch.Tensor:
    generator = torch.Generator().manual_seed(0)
    return torch.rand(1, 3, size, size, generator=generator, dtype=dtype)


def test_parameters_are_shared_across_frames() -> None:
    frame = _frame()
    video = frame.expand(5, -1, -1, -1).contiguous()
    out = augment_video(video, torch.Generator().manual_seed(1))
    assert out.shape == video.shape
    for index in range(1, 5):
        assert torch.equal(out[index], out[0])
    assert (out - video).abs().max() > 0.05  # it did transform the frames
    assert out.min() >= 0 and out.max() <= 1


def test_disabled_is_identity_and_trivial_params_are_identity() -> None:
    video = _frame().expand(3, -1, -1, -1)
    assert augment_video(video, torch.Generator().manual_seed(0), AugmentConfig(enabled=False)) is video
    still = AugmentConfig(perspective=0.0, crop_scale=(1.0, 1.0), crop_ratio=(1.0, 1.0))
    torch.testing.assert_close(augment_video(video, torch.Generator().manual_seed(0), still), video, atol=1e-5, rtol=0)


def test_fill_is_white_outside_the_warped_frame() -> None:
    black = torch.zeros(2, 3, 32, 32)
    config = AugmentConfig(perspective=0.5, crop_scale=(1.0, 1.0), crop_ratio=(1.0, 1.0))
    out = augment_video(black, torch.Generator().manual_seed(3), config)
    assert out.max() == 1.0 and out.min() == 0.0
    # the centre of the frame is always inside the warped frame
    assert torch.equal(out[:, :, 14:18, 14:18], torch.zeros(2, 3, 4, 4))


def test_same_seed_same_params_and_reuse_for_a_reference() -> None:
    a = sample_augment_params(32, 32, torch.Generator().manual_seed(4))
    b = sample_augment_params(32, 32, torch.Generator().manual_seed(4))
    c = sample_augment_params(32, 32, torch.Generator().manual_seed(5))
    assert torch.equal(a.matrix, b.matrix) and not torch.equal(a.matrix, c.matrix)
    video = _frame().expand(2, -1, -1, -1)
    reference = 1 - video
    out_video = augment_video(video, params=a)
    out_reference = augment_video(reference, params=a)
    joint = augment_video(torch.cat([video, reference]), params=a)
    assert torch.equal(joint, torch.cat([out_video, out_reference]))
    # the warp is affine with white fill: A(v) + A(1 − v) = 2 − coverage, coverage in [0, 1]
    coverage = 2 - (out_video + out_reference)
    assert coverage.min() >= -1e-6 and coverage.max() <= 1 + 1e-6
    assert torch.allclose(coverage[:, :, 16, 16], torch.ones(()))


def test_differentiable_against_finite_differences() -> None:
    video = torch.rand(2, 3, 6, 6, dtype=torch.float64, generator=torch.Generator().manual_seed(2)).requires_grad_(True)
    params = sample_augment_params(6, 6, torch.Generator().manual_seed(6))
    assert torch.autograd.gradcheck(lambda x: augment_video(x, params=params), (video,))
    (grad,) = torch.autograd.grad(augment_video(video, params=params).sum(), video)
    assert grad.abs().sum() > 0


def test_homography_maps_the_four_points() -> None:
    source = torch.tensor([[0.0, 0.0], [10.0, 0.0], [10.0, 8.0], [0.0, 8.0]], dtype=torch.float64)
    destination = torch.tensor([[1.0, 2.0], [9.0, 0.5], [11.0, 7.0], [-1.0, 9.0]], dtype=torch.float64)
    matrix = homography_from_points(source, destination)
    mapped = torch.cat([source, torch.ones(4, 1, dtype=torch.float64)], dim=1) @ matrix.T
    torch.testing.assert_close(mapped[:, :2] / mapped[:, 2:], destination)
