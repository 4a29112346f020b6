"""Temporal correction (pfODE): exact start, causality, gradients, no renormalisation."""

from __future__ import annotations


import copy

import pytest
import torch

from flexiclip.errors import FlexiClipError
from flexiclip.motion.temporal_correction import (
    TemporalConfig,
    TemporalCorrection,
    WindowAttention,
    face_context,
    face_context_dim,
    time_features,
)

N_FRAMES = 7
N_FACES = 12




def _inputs(
    n: int = N_FRAMES, f: int = N_FACES, seed: int = 0, noise: float = 0.2
) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    eye = torch.eye(2, dtype=torch.float64)
    jac = eye + noise * torch.randn(n, f, 2, 2, generator=g, dtype=torch.float64)
    ctx = torch.randn(f, face_context_dim(), generator=g, dtype=torch.float64)
    return jac, ctx


def _module(seed: int = 0, **kwargs: object) -> TemporalCorrection:
    torch.manual_seed(seed)
    return TemporalCorrection(TemporalConfig(**kwargs)).double()  # type: ignore[arg-type]


def test_first_frame_is_exactly_zero_and_later_frames_are_small() -> None:
    jac, ctx = _inputs()
    out = _module()(jac, ctx)
    assert out.shape == (N_FRAMES, N_FACES, 2, 2)
    assert torch.equal(out[0], torch.zeros(N_FACES, 2, 2, dtype=torch.float64))
    assert out[1:].abs().max() > 0  # small random start, not an exact zero
    assert out.abs().max() < 0.05  # J^R ≈ 0 at initialisation


def test_disabled_or_single_frame_returns_exact_zeros() -> None:
    jac, ctx = _inputs()
    off = _module(enabled=False)(jac, ctx)
    assert torch.equal(off, torch.zeros_like(jac))
    single = _module()(jac[:1], ctx)
    assert torch.equal(single, torch.zeros_like(jac[:1]))


def test_every_parameter_of_both_attentions_and_f_r_gets_a_gradient() -> None:
    jac, ctx = _inputs()
    jac.requires_grad_(True)
    module = _module()
    weights = torch.randn(N_FRAMES, N_FACES, 2, 2, dtype=torch.float64)
    (module(jac, ctx) * weights).sum().backward()
    names = [name for name, _ in module.named_parameters()]
    for prefix in ("spatial_attention.", "temporal_attention.", "rate."):
        assert any(n.startswith(prefix) for n in names), prefix
    for name, p in module.named_parameters():
        assert p.grad is not None, name
        assert torch.isfinite(p.grad).all(), name
        assert p.grad.abs().max() > 0, name
    assert jac.grad is not None and torch.isfinite(jac.grad).all()
    assert jac.grad.abs().max() > 0


@pytest.mark.parametrize("frame", [1, 3, N_FRAMES - 1])
def test_causality(frame: int) -> None:
    """J^R_t depends on J^P_0 … J^P_t only: a change at frame s leaves t < s intact."""
    jac, ctx = _inputs()
    module = _module(window=3)
    base = module(jac, ctx)
    changed = jac.clone()
    changed[frame] += 0.3 * torch.randn(N_FACES, 2, 2, dtype=torch.float64)
    out = module(changed, ctx)
    torch.testing.assert_close(out[:frame], base[:frame], rtol=0, atol=1e-15)
    # J^P_s enters C^P_W(s), hence J^R_s and everything after it.
    assert ((out[frame:] - base[frame:]).abs().amax(dim=(1, 2, 3)) > 1e-12).all()


def test_first_spatial_jacobian_enters_every_frame() -> None:
    jac, ctx = _inputs()
    module = _module(window=2)
    base = module(jac, ctx)
    changed = jac.clone()
    changed[0] += 0.3
    out = module(changed, ctx)
    assert torch.equal(out[0], base[0])  # J^R_0 = 0 whatever J^P_0 is
    assert ((out[1:] - base[1:]).abs().amax(dim=(1, 2, 3)) > 1e-12).all()


def test_window_attention_respects_the_band_mask() -> None:
    torch.manual_seed(0)
    attn = WindowAttention(5, 5, 8, 2).double()
    n, window = 6, 3
    tokens = torch.randn(4, n, 5, dtype=torch.float64)
    lag = torch.arange(n)[:, None] - torch.arange(n)[None, :]
    band = (lag >= 0) & (lag < window)
    base = attn(tokens, tokens, band)
    other = tokens.clone()
    other[:, 1] += 1.0  # visible from queries 1, 2, 3 only
    out = attn(other, other, band)
    changed = (out - base).abs().amax(dim=(0, 2)) > 1e-12
    assert changed.tolist() == [False, True, True, True, False, False]


def test_single_query_path_matches_the_fused_kernel() -> None:
    torch.manual_seed(0)
    attn = WindowAttention(5, 5, 8, 2).double()
    query = torch.randn(6, 1, 5, dtype=torch.float64)
    tokens = torch.randn(6, 3, 5, dtype=torch.float64)
    fused = attn(query, tokens)[:, 0]
    k, v = attn.keys_values(tokens)
    single = attn.attend_one(attn.queries(query[:, 0]), k.transpose(1, 2), v.transpose(1, 2))
    torch.testing.assert_close(single, fused, rtol=0, atol=1e-12)


def test_gradient_matches_finite_differences() -> None:
    jac, ctx = _inputs(n=4, f=3)
    module = _module(window=3, key_dim=8, hidden=16, init_scale=1.0)
    jac.requires_grad_(True)
    assert torch.autograd.gradcheck(
        lambda j: module(j, ctx), (jac,), eps=1e-6, atol=1e-7, fast_mode=True
    )


def test_no_renormalisation_correction_scales_with_f_r() -> None:
    jac, ctx = _inputs()
    module = _module()
    base = module(jac, ctx)
    for alpha in (0.0, 3.0, 10.0):
        scaled = copy.deepcopy(module)
        with torch.no_grad():
            scaled.rate[-1].weight.mul_(alpha)
            scaled.rate[-1].bias.mul_(alpha)
        out = scaled(jac, ctx)
        # The first Euler step only sees J^R_0 = 0: exactly proportional.
        torch.testing.assert_close(out[1], alpha * base[1], rtol=1e-12, atol=1e-18)
        # Later steps feed J^R back through attention #2, a small effect while
        # J^R is small: the whole correction still scales (no fixed norm).
        ratio = out.norm() / base.norm()
        assert abs(ratio.item() - alpha) <= 0.05 * alpha + 1e-12


def test_faces_with_different_context_get_different_corrections() -> None:
    jac, ctx = _inputs(f=2)
    jac = jac[:, :1].expand(N_FRAMES, 2, 2, 2).clone()  # same J^P on both faces
    out = _module()(jac, ctx)
    assert (out[1:, 0] - out[1:, 1]).abs().max() > 1e-9
    same = _module()(jac, ctx[:1].expand(2, -1))
    torch.testing.assert_close(same[:, 0], same[:, 1], rtol=0, atol=1e-15)


def test_face_context_features() -> None:
    rest = torch.tensor([[0.0, 0.0], [256.0, 0.0], [0.0, 256.0], [256.0, 256.0]], dtype=torch.float64)
    faces = torch.tensor([[0, 1, 2], [1, 3, 2]])
    ctx = face_context(rest, faces, 256, frequencies=2)
    assert ctx.shape == (2, face_context_dim(2)) and ctx.dtype == torch.float64
    torch.testing.assert_close(ctx[0, :2], torch.tensor([-1 / 3, -1 / 3], dtype=torch.float64))
    torch.testing.assert_close(ctx[1, :2], torch.tensor([1 / 3, 1 / 3], dtype=torch.float64))
    torch.testing.assert_close(ctx[:, -1], torch.zeros(2, dtype=torch.float64))  # equal areas
    assert (ctx[:, 2:-1].abs() <= 1).all()


def test_bad_shapes_and_config_raise() -> None:
    jac, ctx = _inputs()
    module = _module()
    with pytest.raises(ValueError):
        module(jac[..., 0], ctx)
    with pytest.raises(ValueError):
        module(jac, ctx[:, :3])
    with pytest.raises(FlexiClipError):
        TemporalCorrection(TemporalConfig(window=1))
    with pytest.raises(FlexiClipError):
        TemporalCorrection(TemporalConfig(key_dim=31))


def _reference_forward(module: TemporalCorrection, jac_spatial: torch.Tensor, ctx: torch.Tensor) -> torch.Tensor:
    """The pfODE written out step by step (the first release's forward), autograd throughout."""
    cfg = module.config
    n, f = jac_spatial.shape[:2]
    tau = torch.arange(n, dtype=jac_spatial.dtype) / (n - 1)
    time = time_features(tau, cfg.time_frequencies)
    eye = torch.eye(2, dtype=jac_spatial.dtype)
    context = torch.cat((time[:, None, :].expand(n, f, time.shape[1]), ctx.expand(n, f, ctx.shape[1])), dim=-1)
    spatial_tokens = torch.cat(((jac_spatial - eye).flatten(2), context), dim=-1)
    lag = torch.arange(n)[:, None] - torch.arange(n)[None, :]
    band = (lag >= 0) & (lag < cfg.window)
    tokens = spatial_tokens.transpose(0, 1)
    c_spatial = module.spatial_attention(tokens, tokens, band).transpose(0, 1)
    attn = module.temporal_attention
    j0 = (jac_spatial[0] - eye).flatten(1)
    current = jac_spatial.new_zeros(f, 4)
    outputs, history = [current], []
    for t in range(1, n):
        history = (history + [torch.cat((current, context[t - 1]), dim=-1)])[-(cfg.window - 1):]
        window = torch.stack(history, dim=1)  # (F, w, D)
        c_temporal = attn(spatial_tokens[t][:, None], window)[:, 0]  # the fused attention kernel
        rate = module.rate(torch.cat((j0, c_spatial[t], c_temporal, context[t]), dim=-1))
        current = current + rate / (n - 1)
        outputs.append(current)
    return torch.stack(outputs).view(n, f, 2, 2)


@pytest.mark.parametrize("window", [2, 4, 9])
def test_forward_and_gradients_match_the_step_by_step_formulation(window: int) -> None:
    jac, ctx = _inputs(n=8, f=5, seed=3, noise=0.3)
    module = _module(seed=window, window=window, init_scale=1.0)  # a large J^R: the feedback matters
    weights = torch.randn(8, 5, 2, 2, dtype=torch.float64, generator=torch.Generator().manual_seed(1))
    grads = []
    for forward in (module, lambda j, c: _reference_forward(module, j, c)):
        j = jac.clone().requires_grad_(True)
        module.zero_grad(set_to_none=True)
        out = forward(j, ctx)
        (out * weights).sum().backward()
        grads.append((out.detach(), j.grad, {n: p.grad.clone() for n, p in module.named_parameters()}))
    (fast, fast_j, fast_p), (ref, ref_j, ref_p) = grads
    assert ref[1:].abs().max() > 1e-2  # the check is not one of zeros
    torch.testing.assert_close(fast, ref, rtol=0, atol=1e-12)
    torch.testing.assert_close(fast_j, ref_j, rtol=1e-10, atol=1e-12)
    for name in ref_p:
        torch.testing.assert_close(fast_p[name], ref_p[name], rtol=1e-10, atol=1e-12, msg=name)


def test_float32_forward_matches_the_formulation_to_rounding() -> None:
    jac, ctx = _inputs(n=24, f=40, seed=5)
    module = _module(seed=2, init_scale=1.0)
    with torch.no_grad():
        ref = _reference_forward(module, jac, ctx)
        fast = module.float()(jac.float(), ctx.float())
    torch.testing.assert_close(fast.double(), ref, rtol=0, atol=1e-6 * ref.abs().max().item())



def test_project_of_three_parts_is_the_layer_of_their_concatenation():
    from flexiclip.motion.window_attention import project

    gen = torch.Generator().manual_seed(0)
    layer = torch.nn.Linear(24, 32).double()
    state = torch.randn(5, 7, 4, generator=gen, dtype=torch.float64, requires_grad=True)
    time = torch.randn(5, 6, generator=gen, dtype=torch.float64)
    face = torch.randn(7, 14, generator=gen, dtype=torch.float64)
    whole = state.detach().clone().requires_grad_(True)
    split = project(layer, (state, time, face))
    context = torch.cat((time[:, None].expand(5, 7, 6), face[None].expand(5, 7, 14)), dim=-1)
    joined = layer(torch.cat((whole, context), dim=-1))
    torch.testing.assert_close(split, joined, rtol=1e-13, atol=1e-13)
    weights = torch.randn(5, 7, 32, generator=gen, dtype=torch.float64)
    grads = torch.autograd.grad((split * weights).sum(), [state, layer.weight, layer.bias])
    grads_joined = torch.autograd.grad((joined * weights).sum(), [whole, layer.weight, layer.bias])
    for a, b in zip(grads, grads_joined):
        torch.testing.assert_close(a, b, rtol=1e-12, atol=1e-12)
    assert project(layer, context.new_ones(2, 24)).shape == (2, 32)  # a plain tensor: the layer itself


@pytest.mark.parametrize("parts", [True, False])
def test_project_with_a_scale_is_the_scaled_projection(parts: bool):
    """``scale`` (the queries' 1/sqrt(d)) scales the weights instead of the result: same values and
    gradients as multiplying the projection afterwards."""
    from flexiclip.motion.window_attention import project

    gen = torch.Generator().manual_seed(1)
    layer = torch.nn.Linear(24, 32).double()
    state = torch.randn(5, 7, 4, generator=gen, dtype=torch.float64, requires_grad=True)
    time = torch.randn(5, 6, generator=gen, dtype=torch.float64)
    face = torch.randn(7, 14, generator=gen, dtype=torch.float64)
    context = torch.cat((time[:, None].expand(5, 7, 6), face[None].expand(5, 7, 14)), dim=-1)
    tokens = (state, time, face) if parts else torch.cat((state, context), dim=-1)
    scaled, after = project(layer, tokens, 0.25), project(layer, tokens) * 0.25
    torch.testing.assert_close(scaled, after, rtol=1e-13, atol=1e-13)
    weights = torch.randn(5, 7, 32, generator=gen, dtype=torch.float64)
    for a, b in zip(torch.autograd.grad((scaled * weights).sum(), [state, layer.weight, layer.bias]),
                    torch.autograd.grad((after * weights).sum(), [state, layer.weight, layer.bias])):
        torch.testing.assert_close(a, b, rtol=1e-12, atol=1e-12)


def test_separable_linear_is_the_dense_product_with_its_gradients():
    from flexiclip.motion.window_attention import separable_linear

    gen = torch.Generator().manual_seed(1)
    time = torch.randn(6, 5, generator=gen, dtype=torch.float64)
    face = torch.randn(9, 15, generator=gen, dtype=torch.float64)
    w_t, w_f, b, extra = (torch.randn(*s, generator=gen, dtype=torch.float64, requires_grad=True)
                          for s in ((64, 5), (64, 15), (64,), (9, 64)))
    out = separable_linear(time, face, w_t, w_f, b, face_extra=extra)
    dense = torch.cat((time[:, None].expand(6, 9, 5), face[None].expand(6, 9, 15)), dim=-1)
    ref = torch.nn.functional.linear(dense, torch.cat((w_t, w_f), dim=1), b) + extra
    assert out.shape == (6, 9, 64) and out.is_contiguous()
    torch.testing.assert_close(out, ref, rtol=1e-13, atol=1e-13)
    weights = torch.randn(6, 9, 64, generator=gen, dtype=torch.float64)
    for a, r in zip(torch.autograd.grad((out * weights).sum(), [w_t, w_f, b, extra]),
                    torch.autograd.grad((ref * weights).sum(), [w_t, w_f, b, extra])):
        torch.testing.assert_close(a, r, rtol=1e-12, atol=1e-12)
