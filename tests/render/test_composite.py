"""render/composite: the fused composite equals the elementwise formulation; channel-major targets."""

from __future__ import annotations

import torch

from flexiclip.render.composite import channel_base, channel_rows, composite_over


def _elementwise(prem: torch.Tensor, bg: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    alpha = prem[:, 3:].clamp(0.0, 1.0)
    return (prem[:, :3] + (1.0 - alpha) * bg.view(1, 3, 1, 1)).clamp(0.0, 1.0), alpha


def test_values_and_gradients_equal_the_elementwise_formulation() -> None:
    g = torch.Generator().manual_seed(0)
    # values below 0 and above 1 so that both clamps bite somewhere, and exact 0 / 1 edges
    prem = 1.6 * torch.rand(3, 4, 5, 6, generator=g, dtype=torch.float64) - 0.3
    prem[0, :, 0, 0] = 0.0
    prem[0, 3, 1, 1] = 1.0
    bg = torch.tensor([1.0, 0.5, 0.2], dtype=torch.float64)
    w_rgb = torch.randn(3, 3, 5, 6, generator=g, dtype=torch.float64)
    w_alpha = torch.randn(3, 1, 5, 6, generator=g, dtype=torch.float64)
    results = []
    for fn in (composite_over, _elementwise):
        x = prem.clone().requires_grad_(True)
        rgb, alpha = fn(x, bg)
        ((rgb * w_rgb).sum() + (alpha * w_alpha).sum()).backward()
        results.append((rgb.detach(), alpha.detach(), x.grad))
    for fast, ref in zip(*results):
        torch.testing.assert_close(fast, ref, rtol=0, atol=0)
    blocked = (results[1][2] == 0).sum()
    assert 0 < blocked < prem.numel()  # the clamps did stop some gradients


def test_only_rgb_or_only_alpha_gets_a_gradient() -> None:
    prem = torch.rand(2, 4, 3, 3, dtype=torch.float64)
    bg = torch.ones(3, dtype=torch.float64)
    for pick in (0, 1):
        x, y = prem.clone().requires_grad_(True), prem.clone().requires_grad_(True)
        composite_over(x, bg)[pick].sum().backward()
        _elementwise(y, bg)[pick].sum().backward()
        torch.testing.assert_close(x.grad, y.grad, rtol=0, atol=1e-15)


def test_without_gradients_the_result_is_the_same() -> None:
    prem = torch.rand(2, 4, 3, 3)
    with torch.no_grad():
        rgb, alpha = composite_over(prem, torch.ones(3))
    ref_rgb, ref_alpha = _elementwise(prem, torch.ones(3))
    assert torch.equal(rgb, ref_rgb) and torch.equal(alpha, ref_alpha)


def test_channel_base_and_rows_lay_out_frames_then_channels() -> None:
    frames, h, w = 3, 2, 4
    cells = torch.arange(frames * h * w)
    flat = channel_rows(channel_base(cells, h * w), h * w)  # (4, S)
    buffer = torch.full((frames * 4 * h * w,), -1)
    for c in range(4):
        buffer[flat[c]] = cells * 10 + c
    image = buffer.view(frames, 4, h, w)
    assert image.min() >= 0  # every slot is hit once
    frame, pixel = 2, 5
    for c in range(4):
        assert int(image[frame, c].flatten()[pixel]) == (frame * h * w + pixel) * 10 + c
