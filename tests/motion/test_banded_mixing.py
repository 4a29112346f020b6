"""Banded causal attention: the C kernel against the masked torch attention, and finite differences."""

from __future__ import annotations

import pytest
import torch

from flexiclip.motion.banded_mixing import banded_mix
from tests._support.native import require_kernel


def _qkv(frames: int, faces: int, dtype: torch.dtype, seed: int = 0) -> list[torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return [torch.randn(frames, faces, 2, 5, generator=g, dtype=dtype).requires_grad_(True) for _ in range(3)]


def _reference(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, window: int) -> torch.Tensor:
    """The definition, query by query."""
    rows = []
    for t in range(q.shape[0]):
        s0 = max(0, t - window + 1)
        scores = (q[t][None] * k[s0:t + 1]).sum(-1)  # (w, F, H)
        w = torch.softmax(scores, dim=0)
        rows.append((w[..., None] * v[s0:t + 1]).sum(0))
    return torch.stack(rows)


@pytest.mark.parametrize("backend", ["torch", "native"])
@pytest.mark.parametrize(("frames", "window"), [(7, 3), (5, 1), (4, 6), (9, 4)])
def test_matches_the_definition(backend: str, frames: int, window: int) -> None:
    """Values and all three gradients (float64) equal the query-by-query softmax."""
    if backend == "native":
        require_kernel("banded_attention", "float64")
    q, k, v = _qkv(frames, 3, torch.float64, seed=frames * window)
    weights = torch.randn(frames, 3, 2, 5, dtype=torch.float64, generator=torch.Generator().manual_seed(1))
    out = banded_mix(q, k, v, window, backend=backend)
    ref = _reference(q, k, v, window)
    torch.testing.assert_close(out, ref, rtol=1e-12, atol=1e-12)
    got = torch.autograd.grad((out * weights).sum(), (q, k, v))
    expected = torch.autograd.grad((ref * weights).sum(), (q, k, v))
    for index, (a, b) in enumerate(zip(got, expected)):
        if window > 1 or index == 2:  # one token: its weight is 1, so q and k get no gradient
            assert b.abs().max() > 1e-3, index
        torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-10, msg=f"input {index}")


def test_native_gradcheck_and_float32() -> None:
    require_kernel("banded_attention", "float64")
    require_kernel("banded_attention", "float32")
    q, k, v = _qkv(6, 4, torch.float64, seed=3)
    assert torch.autograd.gradcheck(lambda *x: banded_mix(*x, 3, backend="native"), (q, k, v), eps=1e-6, atol=1e-7)
    q32, k32, v32 = (x.detach().float().requires_grad_(True) for x in (q, k, v))
    fast = banded_mix(q32, k32, v32, 3, backend="native")
    torch.testing.assert_close(fast.double(), _reference(q, k, v, 3), rtol=2e-6, atol=2e-6)
    fast.square().sum().backward()
    assert all(x.grad is not None and torch.isfinite(x.grad).all() for x in (q32, k32, v32))


def test_native_propagates_nan() -> None:
    require_kernel("banded_attention", "float32")
    q, k, v = (x.detach().float() for x in _qkv(5, 3, torch.float64))
    k[2, 1, 0, 0] = float("nan")  # frame 2, face 1, head 0
    out = banded_mix(q, k, v, 2, backend="native")
    assert torch.isnan(out[2:4, 1, 0]).all()  # the frames that see token 2
    assert torch.isfinite(out[:2]).all() and torch.isfinite(out[4]).all() and torch.isfinite(out[:, 0]).all()
