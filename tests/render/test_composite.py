"""render/composite: the fused composite equals the elementwise formulation; channel-major targets."""

from __future__ import annotations

import pytest
import torch

from flexiclip.render.composite import channel_base, channel_rows, composite_over
from tests._support.native import require_kernel

#: Both backends must give the same values and gradients (the C kernel keeps the torch roundings).
BACKENDS = ("torch", "native")


def _needs(backend: str, real: str = "float64") -> None:
    if backend == "native":
        require_kernel("composite", real, ("-ffp-contract=off",))


def _elementwise(prem: torch.Tensor, bg: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    alpha = prem[:, 3:].clamp(0.0, 1.0)
    return (prem[:, :3] + (1.0 - alpha) * bg.view(1, 3, 1, 1)).clamp(0.0, 1.0), alpha


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
@pytest.mark.parametrize("backend", BACKENDS)
def test_values_and_gradients_equal_the_elementwise_formulation(backend: str, dtype: torch.dtype) -> None:
    _needs(backend, "float64" if dtype == torch.float64 else "float32")
    g = torch.Generator().manual_seed(0)
    # values below 0 and above 1 so that both clamps bite somewhere, and exact 0 / 1 edges
    prem = (1.6 * torch.rand(3, 4, 5, 6, generator=g, dtype=torch.float64) - 0.3).to(dtype)
    prem[0, :, 0, 0] = 0.0
    prem[0, 3, 1, 1] = 1.0
    bg = torch.tensor([1.0, 0.5, 0.2], dtype=dtype)
    w_rgb = torch.randn(3, 3, 5, 6, generator=g, dtype=torch.float64).to(dtype)
    w_alpha = torch.randn(3, 1, 5, 6, generator=g, dtype=torch.float64).to(dtype)
    results = []
    for fn in (lambda p, b: composite_over(p, b, backend=backend), _elementwise):
        x = prem.clone().requires_grad_(True)
        rgb, alpha = fn(x, bg)
        ((rgb * w_rgb).sum() + (alpha * w_alpha).sum()).backward()
        results.append((rgb.detach(), alpha.detach(), x.grad))
    for fast, ref in zip(*results):
        torch.testing.assert_close(fast, ref, rtol=0, atol=0)
    blocked = (results[1][2] == 0).sum()
    assert 0 < blocked < prem.numel()  # the clamps did stop some gradients


@pytest.mark.parametrize("backend", BACKENDS)
def test_only_rgb_or_only_alpha_gets_a_gradient(backend: str) -> None:
    _needs(backend)
    prem = 1.4 * torch.rand(2, 4, 3, 3, dtype=torch.float64) - 0.2
    bg = torch.tensor([1.0, 0.5, 0.2], dtype=torch.float64)
    for pick in (0, 1):
        x, y = prem.clone().requires_grad_(True), prem.clone().requires_grad_(True)
        composite_over(x, bg, backend=backend)[pick].sum().backward()
        _elementwise(y, bg)[pick].sum().backward()
        torch.testing.assert_close(x.grad, y.grad, rtol=0, atol=1e-15)


@pytest.mark.parametrize("backend", BACKENDS)
def test_without_gradients_the_result_is_the_same(backend: str) -> None:
    _needs(backend, "float32")
    prem = 1.4 * torch.rand(2, 4, 3, 3) - 0.2
    with torch.no_grad():
        rgb, alpha = composite_over(prem, torch.ones(3), backend=backend)
    ref_rgb, ref_alpha = _elementwise(prem, torch.ones(3))
    assert torch.equal(rgb, ref_rgb) and torch.equal(alpha, ref_alpha)


def test_native_gradcheck_in_float64() -> None:
    _needs("native")
    g = torch.Generator().manual_seed(1)
    # away from the clamps' edges, where the derivative jumps
    prem = 1.6 * torch.rand(2, 4, 3, 4, generator=g, dtype=torch.float64) - 0.3
    prem = torch.where((prem - 0.0).abs() < 0.05, prem + 0.1, prem)
    prem = torch.where((prem - 1.0).abs() < 0.05, prem + 0.1, prem).requires_grad_(True)
    bg = torch.tensor([0.9, 0.4, 0.1], dtype=torch.float64)
    assert torch.autograd.gradcheck(lambda p: composite_over(p, bg, backend="native"), (prem,))


def test_native_nan_propagates_as_in_torch() -> None:
    _needs("native", "float32")
    prem = torch.rand(1, 4, 2, 2)
    prem[0, 0, 0, 0] = float("nan")  # a colour
    prem[0, 3, 1, 1] = float("nan")  # a coverage: every channel of that pixel
    for backend in BACKENDS:
        rgb, alpha = composite_over(prem, torch.ones(3), backend=backend)
        assert torch.isnan(rgb[0, 0, 0, 0]) and torch.isnan(alpha[0, 0, 1, 1])
        assert torch.isnan(rgb[0, :, 1, 1]).all() and int(torch.isnan(rgb).sum()) == 4


def test_a_non_contiguous_buffer_and_a_bad_backend() -> None:
    _needs("native", "float32")
    prem = (1.4 * torch.rand(2, 3, 3, 4) - 0.2).permute(0, 3, 1, 2)  # (2, 4, 3, 3), not contiguous
    for a, b in zip(composite_over(prem, torch.ones(3), backend="native"), _elementwise(prem, torch.ones(3))):
        assert torch.equal(a, b)
    with pytest.raises(ValueError, match="backend"):
        composite_over(prem, torch.ones(3), backend="c")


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
