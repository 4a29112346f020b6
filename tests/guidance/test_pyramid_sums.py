"""pyramid_sums: the target prior's squared norms equal the elementwise formulation, values and gradients."""

from __future__ import annotations

import pytest
import torch

from flexiclip.guidance.pyramid_sums import pyramid_level, pyramid_sums, smooth_binomial


def _elementwise(video: torch.Tensor, target: torch.Tensor, factors: tuple[int, ...],
                 reference: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
    """The autograd graph the node replaces."""
    residual = video - target
    sums = torch.stack([pyramid_level(residual, f).square().sum() for f in factors])
    flow = video.new_zeros(()) if reference is None else (video - reference).square().sum()
    return sums, flow


@pytest.mark.parametrize("shape", [(2, 3, 64, 64), (3, 3, 37, 29), (1, 1, 16, 48)])
@pytest.mark.parametrize("with_reference", [True, False])
def test_values_and_gradients_match_the_elementwise_losses(shape: tuple[int, ...], with_reference: bool) -> None:
    gen = torch.Generator().manual_seed(3)
    video = torch.rand(shape, generator=gen, dtype=torch.float64, requires_grad=True)
    target = torch.rand(shape, generator=gen, dtype=torch.float64)
    reference = torch.rand(shape, generator=gen, dtype=torch.float64) if with_reference else None
    factors = (1, 4, 16)  # 37 × 29 is not a multiple of 4 or 16: the ceil-mode edge cells
    weights = torch.rand(3, generator=gen, dtype=torch.float64)
    flow_weight = 0.7
    sums, flow = pyramid_sums(video, target, factors, reference)
    (grad,) = torch.autograd.grad((sums * weights).sum() + flow_weight * flow, video)
    sums_ref, flow_ref = _elementwise(video, target, factors, reference)
    (grad_ref,) = torch.autograd.grad((sums_ref * weights).sum() + flow_weight * flow_ref, video)
    torch.testing.assert_close(sums, sums_ref.detach(), rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(flow, flow_ref.detach(), rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(grad, grad_ref, rtol=1e-12, atol=1e-13)
    if not with_reference:
        assert float(flow.detach()) == 0.0


def test_gradcheck_float64() -> None:
    gen = torch.Generator().manual_seed(5)
    video = torch.rand(2, 2, 9, 11, generator=gen, dtype=torch.float64, requires_grad=True)
    target, reference = (torch.rand(2, 2, 9, 11, generator=gen, dtype=torch.float64) for _ in range(2))
    assert torch.autograd.gradcheck(lambda x: pyramid_sums(x, target, (1, 3, 4), reference), (video,))
    assert torch.autograd.gradcheck(lambda x: pyramid_sums(x, target, (2,))[0], (video,))


def test_a_level_of_factor_one_is_the_squared_residual_and_the_target_gets_no_gradient() -> None:
    video = torch.full((1, 3, 8, 8), 0.5, requires_grad=True)
    target = torch.zeros(1, 3, 8, 8, requires_grad=True)
    sums, _ = pyramid_sums(video, target, (1,))
    assert float(sums[0].detach()) == pytest.approx(0.25 * 192)
    sums.sum().backward()
    assert target.grad is None
    assert video.grad is not None
    torch.testing.assert_close(video.grad, torch.ones_like(video))  # 2 r


def test_smooth_binomial_is_the_depthwise_3x3_binomial_with_replicated_edges() -> None:
    gen = torch.Generator().manual_seed(5)
    x = torch.randn(2, 3, 7, 5, generator=gen, dtype=torch.float64)
    taps = torch.tensor([1.0, 2.0, 1.0], dtype=torch.float64)
    kernel = (taps[:, None] * taps[None, :] / 16.0).expand(3, 1, 3, 3)
    ref = torch.nn.functional.conv2d(torch.nn.functional.pad(x, (1, 1, 1, 1), mode="replicate"), kernel, groups=3)
    torch.testing.assert_close(smooth_binomial(x), ref, rtol=1e-14, atol=1e-14)
    # a strided view (as the cell pyramid passes) gives the same
    torch.testing.assert_close(smooth_binomial(x.transpose(0, 1).contiguous().transpose(0, 1)), ref,
                               rtol=1e-14, atol=1e-14)
    # corner: (4·x00 + 2·x01 + 2·x10 + x11 ... replicated) written out for the top-left pixel
    p = torch.nn.functional.pad(x, (1, 1, 1, 1), mode="replicate")[0, 0, :3, :3]
    torch.testing.assert_close(smooth_binomial(x)[0, 0, 0, 0], (p * kernel[0, 0]).sum(), rtol=1e-14, atol=1e-14)
    assert torch.autograd.gradcheck(smooth_binomial, (x[:, :, :4, :3].clone().requires_grad_(True),))
    flat = torch.full((1, 1, 4, 6), 2.5, dtype=torch.float64)
    torch.testing.assert_close(smooth_binomial(flat), flat)  # the weights sum to one, edges included


def test_squared_norm_and_its_gradient() -> None:
    from flexiclip.guidance.pyramid_sums import squared_norm

    gen = torch.Generator().manual_seed(8)
    x = torch.randn(3, 5, 4, generator=gen, dtype=torch.float64).transpose(0, 2)  # a strided view too
    torch.testing.assert_close(squared_norm(x), x.square().sum(), rtol=1e-14, atol=1e-14)
    leaf = x.clone().requires_grad_(True)
    assert torch.autograd.gradcheck(squared_norm, (leaf,))
    (grad,) = torch.autograd.grad(3.0 * squared_norm(leaf), leaf)
    torch.testing.assert_close(grad, 6.0 * x, rtol=1e-14, atol=1e-14)
