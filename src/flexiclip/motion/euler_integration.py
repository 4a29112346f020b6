"""The Euler loop of the temporal module as one autograd node with a hand-written backward.

:class:`~flexiclip.motion.temporal_correction.TemporalCorrection` batches everything that
does not depend on ``J^R`` before the loop; what is left is inherently sequential, frame
after frame, on ``(F, 64)`` tensors, where autograd's bookkeeping (a graph node and saved
tensors per op, per frame) costs as much as the arithmetic. :func:`euler_integrate` runs
the loop without a graph and keeps only what the backward needs; the backward runs the
loop in reverse for the data gradients and computes every weight gradient afterwards,
batched over all frames (one matrix product each instead of one per frame). The tokens'
``J^R``-free part and ``f_R``'s first layer without ``C^R`` come in their parts
(:class:`TokenParts`, :class:`FirstLayer`): the C loop (:mod:`~flexiclip.motion.euler_loop_native`)
sums them block by block, so the ``(N−1, F, 64)`` sums and their gradients are never written
out for other products and sums to read back.

At step ``t = 1 … N−1``, from the state ``x_{t−1}`` ``(F, 4)`` (``x_0 = 0``)::

    kv_{t−1} = kv_face + kv_frame[t−1] + x_{t−1} · kv_state  (F, 2, H, d): key, value
    w        = softmax_s(⟨q_t, k_s⟩),  s = t−W+1 … t−1 (≥ 0)  (the newest W − 1 tokens)
    m        = Σ_s w_s v_s                                    (F, H·d)
    h1       = pre_face + pre_frame[t−1] + C[t−1] · W_Cᵀ + m · fold
    h2       = SiLU(h1) · W2ᵀ + b2
    x_t      = x_{t−1} + Δτ · (SiLU(h2) · W3ᵀ + b3)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import torch
from torch import Tensor
from torch.autograd.function import FunctionCtx

from flexiclip.motion.euler_loop_native import EulerLoopNative
from flexiclip.native.binding import check_backend, native_missing
from flexiclip.native.euler_loop import euler_loop_kernel

__all__ = ["FirstLayer", "TokenParts", "euler_integrate"]


class TokenParts(NamedTuple):
    """The tokens' ``J^R``-free part (their keys and values but the state's term), in parts: the
    token of frame ``s`` (``0 … N−2``) is ``per_face + per_frame[s]`` (:meth:`frames`)."""

    per_face: Tensor  #: (F, 2·H·d): the terms of each face (its context)
    per_frame: Tensor  #: (N−1, 2·H·d): the terms of each frame (its time, the values' bias)

    def frames(self) -> Tensor:
        """The sum, ``(N−1, F, 2·H·d)`` (a fresh tensor, differentiable in both parts)."""
        summed: Tensor = self.per_face[None] + self.per_frame[:, None]
        return summed


class FirstLayer(NamedTuple):
    """``f_R``'s first layer without ``C^R``, in parts: frame ``t``'s (``1 … N−1``) is
    ``per_face + per_frame[t−1] + context[t−1] · weightᵀ`` (:meth:`frames`)."""

    per_face: Tensor  #: (F, hidden): the terms of each face (its ``J^P_0``, its context)
    per_frame: Tensor  #: (N−1, hidden): the terms of each frame (its time, the bias)
    context: Tensor  #: (N−1, F, K): ``C^P`` of frames ``1 … N−1``
    weight: Tensor  #: (hidden, K): the layer's columns of ``C^P``

    def frames(self) -> Tensor:
        """The sum, ``(N−1, F, hidden)`` (a fresh tensor, differentiable in every part)."""
        summed: Tensor = torch.addmm((self.per_face[None] + self.per_frame[:, None]).flatten(0, 1),
                                     self.context.flatten(0, 1), self.weight.t())
        return summed.view(*self.context.shape[:2], -1)


def _silu(h: Tensor, out: Tensor) -> Tensor:
    """``SiLU(h)`` written into ``out``."""
    return torch.sigmoid(h, out=out).mul_(h)


def _silu_backward(grad: Tensor, h: Tensor, out: Tensor) -> Tensor:
    """``grad · SiLU'(h)`` (one fused kernel) written into ``out``."""
    result: Tensor = torch.ops.aten.silu_backward.grad_input(grad, h, grad_input=out)
    return result


class _EulerLoop(torch.autograd.Function):
    """The torch loop. Forward: without a graph; backward: the loop reversed (see the module doc)."""

    @staticmethod
    def forward(ctx: FunctionCtx, q_frames: Tensor, kv_frames: Tensor, pre_frames: Tensor, kv_state: Tensor,
                fold: Tensor, w2: Tensor, b2: Tensor, w3: Tensor, b3: Tensor, window: int, dtau: float) -> Tensor:
        ctx.window, ctx.dtau = window, dtau  # type: ignore[attr-defined]
        num_frames, num_faces, heads, head_dim = q_frames.shape
        states = q_frames.new_zeros(num_frames, num_faces, 4)
        kv_all = q_frames.new_empty(num_frames - 1, num_faces, 2, heads, head_dim)
        h1_all = pre_frames.new_empty(pre_frames.shape)
        h2_all, a1_all, a2_all = torch.empty_like(h1_all), torch.empty_like(h1_all), torch.empty_like(h1_all)
        mixed_all = q_frames.new_empty(num_frames - 1, num_faces, heads, head_dim)
        weights: list[Tensor] = []
        current = states[0]
        for t in range(1, num_frames):
            i, s0 = t - 1, max(0, t - window + 1)
            kv_all[i] = torch.addmm(kv_frames[i], current, kv_state).view(num_faces, 2, heads, head_dim)
            keys, values = kv_all[s0:t, :, 0], kv_all[s0:t, :, 1]  # (w, F, H, d)
            w = torch.softmax((keys * q_frames[t]).sum(-1), dim=0)  # (w, F, H)
            weights.append(w)
            mixed = torch.sum(w[..., None] * values, dim=0, out=mixed_all[i])  # (F, H, d)
            h1 = torch.addmm(pre_frames[i], mixed.flatten(1), fold, out=h1_all[i])
            h2 = torch.addmm(b2, _silu(h1, a1_all[i]), w2.t(), out=h2_all[i])
            # a 4-column product, transposed: several times faster on the CPU's BLAS (see addmm_into)
            rate = torch.addmm(b3[:, None], w3, _silu(h2, a2_all[i]).t()).t()
            current = torch.add(current, rate, alpha=dtau, out=states[t])
        ctx.save_for_backward(q_frames, kv_all, mixed_all, h1_all, h2_all, a1_all, a2_all, states, kv_state, fold, w2,
                              w3, *weights)
        return states

    @staticmethod
    def backward(ctx: Any, grad_states: Tensor) -> tuple[Tensor | None, ...]:
        need = ctx.needs_input_grad
        d_q, d_kv, d_h1, d_h2, d_rate, states, mixed_all, a1, a2 = _loop_backward(ctx, grad_states, need[0])
        return _weight_grads(need, d_q, d_kv, d_h1, d_h2, d_rate, states, mixed_all, a1, a2)


def _loop_backward(ctx: Any, grad_states: Tensor, need_q: bool) -> tuple[Any, ...]:
    """The torch loop reversed: ``d_q`` (or ``None``), ``d_kv``, ``d_h1``, ``d_h2``, ``d_rate``, and
    the saved ``states``, ``mixed_all``, ``a1``, ``a2`` the weight gradients need."""
    q_frames, kv_all, mixed_all, h1_all, h2_all, a1, a2, states, kv_state, fold, w2, w3, *weights = (
        ctx.saved_tensors)
    window, dtau = ctx.window, ctx.dtau
    num_frames, num_faces, heads, head_dim = q_frames.shape
    d_kv = torch.zeros_like(kv_all)
    d_h1 = torch.empty_like(h1_all)
    d_h2 = torch.empty_like(h2_all)
    d_rate = states.new_empty(num_frames - 1, num_faces, 4)
    # d score / d q is not needed inside the loop: kept per step by lag l = t − s
    # (token s of step t), d q summed after it
    d_scores = q_frames.new_zeros(window - 1, num_frames - 1, num_faces, heads)
    fold_t = fold.t()
    gx = grad_states[num_frames - 1]
    for t in range(num_frames - 1, 0, -1):  # gx: the whole gradient of x_t
        i, s0 = t - 1, max(0, t - window + 1)
        dr = torch.mul(gx, dtau, out=d_rate[i])
        dh2 = _silu_backward(dr @ w3, h2_all[i], d_h2[i])
        dh1 = _silu_backward(dh2 @ w2, h1_all[i], d_h1[i])
        d_mixed = (dh1 @ fold_t).view(num_faces, heads, head_dim)
        w = weights[i]
        values = kv_all[s0:t, :, 1]
        d_w = (values * d_mixed).sum(-1)  # (w, F, H)
        d_kv[s0:t, :, 1] += w[..., None] * d_mixed
        d_score = w * (d_w - (w * d_w).sum(0, keepdim=True))
        d_scores[: t - s0, i] = d_score.flip(0)  # lag 1 (token t − 1) first
        d_kv[s0:t, :, 0] += d_score[..., None] * q_frames[t]
        # token t − 1 (made from x_{t−1}) has all its gradient now: steps t … t+W−2 used it
        gx = torch.addmm((gx + grad_states[i]).t(), kv_state, d_kv[i].view(num_faces, -1).t()).t()
    d_q = None
    if need_q:
        d_q = torch.zeros_like(q_frames)
        keys_all = kv_all[:, :, 0].contiguous()
        for lag in range(1, min(window, num_frames)):  # d q_t += d score(t, s = t − lag) · k_s
            d_q[lag:] += d_scores[lag - 1, lag - 1:, ..., None] * keys_all[: num_frames - lag]
    d_kv_flat = d_kv.view(num_frames - 1, num_faces, -1)
    return d_q, d_kv_flat, d_h1, d_h2, d_rate, states, mixed_all, a1, a2


def _flat(x: Tensor) -> Tensor:
    """``(..., C)`` as ``(rows, C)``: (N−1)·F rows of a per-frame, per-face tensor."""
    return x.reshape(-1, x.shape[-1])


def _weight_grads(need: tuple[bool, ...], d_q: Tensor | None, d_kv: Tensor, d_h1: Tensor, d_h2: Tensor,
                  d_rate: Tensor, states: Tensor, mixed_all: Tensor, a1: Tensor,
                  a2: Tensor) -> tuple[Tensor | None, ...]:
    """Every input's gradient from the torch loop's: the weights' batched over all frames (one product each)."""
    return (
        d_q if need[0] else None,
        d_kv if need[1] else None,
        d_h1 if need[2] else None,
        _flat(states[:-1]).t() @ _flat(d_kv) if need[3] else None,
        _flat(mixed_all.flatten(2)).t() @ _flat(d_h1) if need[4] else None,
        _flat(d_h2).t() @ _flat(a1) if need[5] else None,
        d_h2.sum((0, 1)) if need[6] else None,
        _flat(d_rate).t() @ _flat(a2) if need[7] else None,
        d_rate.sum((0, 1)) if need[8] else None,
        None,
        None,
    )


def euler_integrate(q_frames: Tensor, tokens: TokenParts, first: FirstLayer, kv_state: Tensor, fold: Tensor,
                    w2: Tensor, b2: Tensor, w3: Tensor, b3: Tensor, window: int, dtau: float,
                    backend: str = "auto") -> Tensor:
    """Integrate the temporal Jacobians' ODE (the module doc's loop); differentiable in every tensor.

    Parameters
    ----------
    q_frames : Tensor
        ``(N, F, H, d)`` queries of the temporal attention, already scaled by ``1/sqrt(d)``.
    tokens : TokenParts
        The ``J^R``-free part of the keys and values of the tokens of frames ``0 … N−2``
        (keys first, then values, each ``(H, d)``-major), in its parts.
    first : FirstLayer
        ``f_R``'s first layer at frames ``1 … N−1`` without ``C^R``, in its parts.
    kv_state : Tensor
        ``(4, 2·H·d)`` the keys' and values' weights of ``vec(J^R)``.
    fold : Tensor
        ``(H·d, hidden)`` the attention's out-projection folded into ``f_R``'s first layer.
    w2, b2, w3, b3 : Tensor
        ``f_R``'s last two layers: ``(hidden, hidden)``, ``(hidden,)``, ``(4, hidden)``, ``(4,)``.
    window : int
        ``W``: the attention sees the newest ``W − 1`` tokens.
    dtau : float
        ``Δτ``, the Euler step.
    backend : str
        ``auto`` (default): the whole loop in C (:mod:`~flexiclip.motion.euler_loop_native`)
        where the kernel runs, else torch;
        ``native`` (or ``RuntimeError``); ``torch``. Same values and gradients to rounding.

    Returns
    -------
    Tensor
        ``(N, F, 4)`` states ``vec(J^R_t)``; row 0 is zero.
    """
    check_backend(backend)
    kernel = None
    if backend != "torch":
        heads, head_dim = q_frames.shape[2:]
        kernel = euler_loop_kernel(q_frames.dtype, q_frames.device, window, first.per_face.shape[-1],
                                   heads * head_dim, heads)
    if kernel is None:
        native_missing(backend, "Euler-loop kernel", f"{q_frames.dtype} on {q_frames.device}, window {window}")
        loop: Callable[..., Tensor] = _EulerLoop.apply
        return loop(q_frames, tokens.frames(), first.frames(), kv_state, fold, w2, b2, w3, b3, window, dtau)
    native: Callable[..., Tensor] = EulerLoopNative.apply
    return native(q_frames, *tokens, *first, kv_state, fold, w2, b2, w3, b3, window, dtau, kernel)
