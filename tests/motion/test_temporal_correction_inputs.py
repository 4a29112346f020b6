"""Temporal correction: its input checks and messages, the context width, dtype and device."""

from __future__ import annotations

import pytest
import torch

from flexiclip.errors import FlexiClipError
from flexiclip.motion.temporal_correction import (
    TemporalConfig,
    TemporalCorrection,
    WindowAttention,
    banded_attention,
)


def _module(**kwargs: object) -> TemporalCorrection:
    torch.manual_seed(0)
    return TemporalCorrection(TemporalConfig(key_dim=8, hidden=16, **kwargs))  # type: ignore[arg-type]


def _jacobians(frames: int, faces: int, dtype: torch.dtype = torch.float64) -> torch.Tensor:
    g = torch.Generator().manual_seed(1)
    return (torch.eye(2, dtype=torch.float64) + 0.2 * torch.randn(frames, faces, 2, 2, generator=g,
                                                                  dtype=torch.float64)).to(dtype)


def test_messages_of_bad_configs() -> None:
    with pytest.raises(FlexiClipError) as caught:
        TemporalCorrection(TemporalConfig(window=1))
    assert str(caught.value) == "temporal window must be at least 2 frames, got 1"
    with pytest.raises(FlexiClipError) as caught:
        WindowAttention(5, 5, 9, 2)
    assert str(caught.value) == "key_dim 9 is not divisible by num_heads 2"


@pytest.mark.parametrize(("shape", "message"), [
    ((6, 4, 2), "jac_spatial must be (N, F, 2, 2), got (6, 4, 2)"),
    ((6, 4, 2, 3), "jac_spatial must be (N, F, 2, 2), got (6, 4, 2, 3)"),
    ((6, 4, 3, 2), "jac_spatial must be (N, F, 2, 2), got (6, 4, 3, 2)"),
    ((1, 6, 4, 2, 2), "jac_spatial must be (N, F, 2, 2), got (1, 6, 4, 2, 2)"),
])
def test_bad_jacobians_are_refused_with_their_shape(shape: tuple[int, ...], message: str) -> None:
    module = _module().double()
    with pytest.raises(ValueError) as caught:
        module(torch.zeros(shape, dtype=torch.float64), torch.zeros(4, 15, dtype=torch.float64))
    assert str(caught.value) == message


def test_a_context_of_the_wrong_width_is_refused_with_both_shapes() -> None:
    module = _module().double()
    with pytest.raises(ValueError) as caught:
        module(_jacobians(6, 4), torch.zeros(4, 3, dtype=torch.float64))
    assert str(caught.value) == "face_context must be (4, 15), got (4, 3)"


def test_an_explicit_context_width_sizes_the_tokens() -> None:
    """``context_dim`` given: the tokens are ``4 + (1 + 2K) + C`` wide and a context of ``C`` is taken."""
    module = _module(time_frequencies=1, context_frequencies=3)
    explicit = TemporalCorrection(module.config, context_dim=7).double()
    assert explicit.context_dim == 7
    assert explicit.spatial_attention.query.in_features == 4 + 3 + 7
    assert explicit.rate[0].in_features == 4 + 2 * 8 + 3 + 7
    out = explicit(_jacobians(5, 3), torch.randn(3, 7, dtype=torch.float64))
    assert out.shape == (5, 3, 2, 2)
    with pytest.raises(ValueError, match=r"face_context must be \(3, 7\)"):
        explicit(_jacobians(5, 3), torch.randn(3, 15, dtype=torch.float64))


def test_two_frames_take_one_euler_step() -> None:
    """Only one frame short-cuts to zeros: two frames take one step of ``Δτ = 1``."""
    module = _module(init_scale=1.0).double()
    out = module(_jacobians(2, 3), torch.randn(3, 15, dtype=torch.float64))
    assert torch.equal(out[0], torch.zeros(3, 2, 2, dtype=torch.float64))
    assert out[1].abs().min() > 1e-6


def test_bfloat16_runs_in_bfloat16() -> None:
    """Output dtype is the input's (with the module in that dtype), close to the float64 result."""
    module = _module(init_scale=1.0)
    ctx = torch.randn(3, 15, generator=torch.Generator().manual_seed(2))
    ref = module.double()(_jacobians(6, 3), ctx.double())
    out = module.to(torch.bfloat16)(_jacobians(6, 3, torch.bfloat16), ctx.to(torch.bfloat16))
    assert out.dtype == torch.bfloat16
    assert (out.double() - ref).abs().max() < 0.05 * ref.abs().max()


def test_everything_is_made_on_the_inputs_device() -> None:
    """Frame times, identity and band mask on the inputs' device (meta: placed without computing;
    a CPU tensor mixed in fails, standing in for CUDA in a CPU test)."""
    module = _module().to("meta")
    out = module(torch.empty(5, 3, 2, 2, device="meta"), torch.empty(3, 15, device="meta"))
    assert out.device.type == "meta" and out.shape == (5, 3, 2, 2)
    tokens = torch.empty(5, 3, 24, device="meta")
    assert banded_attention(module.spatial_attention, tokens, 3).device.type == "meta"


@pytest.mark.parametrize("window", [1, 2, 4])
def test_banded_attention_of_whole_tokens_is_the_masked_forward(window: int) -> None:
    """A plain ``(N, F, D)`` tensor: frame ``t`` attends to frames ``t − W + 1 … t`` of its face."""
    torch.manual_seed(0)
    attention = WindowAttention(6, 6, 8, 2).double()
    frames, faces = 5, 3  # N ≠ F: the frames are the first axis
    state = torch.randn(frames, faces, 4, dtype=torch.float64)
    time, face = torch.randn(frames, 1, dtype=torch.float64), torch.randn(faces, 1, dtype=torch.float64)
    tokens = torch.cat((state, time[:, None].expand(frames, faces, 1), face[None].expand(frames, faces, 1)), dim=-1)
    lag = torch.arange(frames)[:, None] - torch.arange(frames)[None, :]
    band = (lag >= 0) & (lag < window)
    by_face = tokens.transpose(0, 1)  # (F, N, D)
    expected = attention(by_face, by_face, band).transpose(0, 1)
    out = banded_attention(attention, tokens, window)
    assert out.shape == (frames, faces, 8)
    torch.testing.assert_close(out, expected, rtol=0, atol=1e-12)
    parts = banded_attention(attention, (state, time, face), window)  # the token's three parts
    torch.testing.assert_close(parts, expected, rtol=0, atol=1e-12)
