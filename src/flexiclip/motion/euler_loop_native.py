"""The Euler loop of :mod:`flexiclip.motion.euler_integration` as one C pass (:mod:`flexiclip.native.euler_loop`).

The loop is sequential in time but not across faces: each face's ODE is its own (the
temporal attention looks at the face's own earlier tokens), and only the weights are
shared. The C code runs each step block of faces by block of faces, every part of the step
(the token, the attention, ``f_R``'s three layers, the Euler update) on a block's rows while
they are in cache, with the BLAS's register blocking for the products; the backward runs
the loop reversed the same way and adds up the weight gradients of ``fold``, ``w2``, ``b2``
and ``w3`` one block at a time. Before it, the products were torch's, each over all ``F``
rows, with C passes for the attention and the SiLUs between them, every one streaming
``(F, 64)`` rows through memory: the fused loop took 5–8 % off the command's whole step
(``benchmarks/README.md``). The values are the torch loop's to rounding (float32: about
1e-6 relative; float64: 1e-15).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import torch
from torch import Tensor
from torch.autograd.function import FunctionCtx

from flexiclip.native.euler_loop import EulerLoopKernel

__all__ = ["EulerLoopNative", "NativeGrads", "backward_native", "forward_native"]


def forward_native(kernel: EulerLoopKernel, q_frames: Tensor, kv_frames: Tensor, pre_face: Tensor, pre_frame: Tensor,
                   context: Tensor, context_weight: Tensor, kv_state: Tensor, fold: Tensor, w2: Tensor, b2: Tensor,
                   w3: Tensor, b3: Tensor, window: int, dtau: float,
                   overwrite: bool = False) -> tuple[Tensor, tuple[Tensor, ...]]:
    """``(states (N, F, 4), saved)``: the loop forward, and what :func:`backward_native` needs.

    ``f_R``'s first layer without ``C^R`` comes in its parts (``pre_face``, ``pre_frame``,
    ``context``, ``context_weight``: :class:`~flexiclip.motion.euler_integration.FirstLayer`)
    and is summed inside the loop, block by block. With ``overwrite`` the tokens are completed
    in place in ``kv_frames`` (contiguous: an alias outside autograd, which saves it as the
    loop's own tensor); else in a copy.
    """
    num_frames, num_faces, heads, head_dim = q_frames.shape
    _check_inputs(q_frames, kv_frames, pre_face, pre_frame, context, context_weight, kv_state, fold, w2, b2, w3, b3)
    q = _plain(q_frames)
    kv = kv_frames.detach() if overwrite else kv_frames.detach().clone(memory_format=torch.contiguous_format)
    ctx = _plain(context)
    hidden = pre_face.shape[-1]
    h1 = q.new_empty(num_frames - 1, num_faces, hidden)
    mixed = q.new_empty(num_frames - 1, num_faces, heads * head_dim)
    h2 = torch.empty_like(h1)
    weights = q.new_empty(num_frames - 1, num_faces, heads, window - 1)
    states = q.new_empty(num_frames, num_faces, 4)
    kernel.forward(q, kv, _plain(pre_face), _plain(pre_frame), ctx, _plain(context_weight), h1, _plain(kv_state),
                   _plain(fold), _plain(w2), _plain(b2), _plain(w3), _plain(b3), window, dtau, mixed, h2, weights,
                   states)
    return states, (q, kv, ctx, mixed, h1, h2, weights)


class NativeGrads(NamedTuple):
    """What :func:`backward_native` returns: the data gradients and the loop's weight gradients."""

    d_q: Tensor  #: (N, F, H, d)
    d_kv: Tensor  #: (N−1, F, 2·H·d)
    d_context: Tensor  #: (N−1, F, K)
    d_pre_face: Tensor  #: (F, hidden)
    d_pre_frame: Tensor  #: (N−1, hidden)
    d_context_weight: Tensor  #: (hidden, K)
    d_fold: Tensor  #: (H·d, hidden)
    d_w2: Tensor  #: (hidden, hidden)
    d_b2: Tensor  #: (hidden,)
    d_w3: Tensor  #: (4, hidden)
    d_rate: Tensor  #: (N−1, F, 4), Δτ times the states' gradient at each step (b3's, summed)


def backward_native(kernel: EulerLoopKernel, grad_states: Tensor, saved: tuple[Tensor, ...], kv_state: Tensor,
                    context_weight: Tensor, fold: Tensor, w2: Tensor, w3: Tensor, window: int,
                    dtau: float) -> NativeGrads:
    """The loop reversed: the data gradients, those of the first layer's parts, and those of
    ``context_weight``, ``fold``, ``w2``, ``b2`` and ``w3`` (``kv_state``'s is the caller's, one
    product of the states and ``d_kv``)."""
    q, kv, ctx, mixed, h1, h2, weights = saved
    num_frames, num_faces = q.shape[:2]
    hidden = h1.shape[-1]
    # every row of these is written by the C loop (a token's on its first use): no zeroing pass
    d_q, d_kv, d_ctx = torch.empty_like(q), torch.empty_like(kv), torch.empty_like(ctx)
    d_rate = q.new_empty(num_frames - 1, num_faces, 4)
    d_face = q.new_zeros(num_faces, hidden)
    d_ws = context_weight.new_zeros(context_weight.shape)
    d_fold, d_w2, d_w3 = fold.new_zeros(fold.shape), w2.new_zeros(w2.shape), w3.new_zeros(w3.shape)
    # summed over every face (and frame): in float64
    d_frame = torch.zeros(num_frames - 1, hidden, dtype=torch.float64)
    d_b2 = torch.zeros(hidden, dtype=torch.float64)
    kernel.backward(_plain(grad_states), q, kv, ctx, mixed, h1, h2, weights, _plain(kv_state),
                    _plain(context_weight), _plain(fold), _plain(w2), _plain(w3), window, dtau, d_q, d_kv, d_ctx,
                    d_face, d_frame, d_ws, d_fold, d_w2, d_b2, d_w3, d_rate)
    return NativeGrads(d_q, d_kv, d_ctx, d_face, d_frame.to(q.dtype), d_ws, d_fold, d_w2, d_b2.to(q.dtype), d_w3,
                       d_rate)


class EulerLoopNative(torch.autograd.Function):
    """The loop in C as one autograd node: forward :func:`forward_native`, backward :func:`backward_native`."""

    @staticmethod
    def forward(ctx: FunctionCtx, q_frames: Tensor, kv_frames: Tensor, pre_face: Tensor, pre_frame: Tensor,
                context: Tensor, context_weight: Tensor, kv_state: Tensor, fold: Tensor, w2: Tensor, b2: Tensor,
                w3: Tensor, b3: Tensor, window: int, dtau: float, kernel: EulerLoopKernel,
                overwrite: bool) -> Tensor:
        ctx.window, ctx.dtau, ctx.kernel = window, dtau, kernel  # type: ignore[attr-defined]
        states, saved = forward_native(kernel, q_frames, kv_frames, pre_face, pre_frame, context, context_weight,
                                       kv_state, fold, w2, b2, w3, b3, window, dtau, overwrite)
        ctx.save_for_backward(*saved, states, kv_state, context_weight, fold, w2, w3)
        return states

    @staticmethod
    def backward(ctx: Any, grad_states: Tensor) -> tuple[Tensor | None, ...]:
        need = ctx.needs_input_grad
        *saved, states, kv_state, context_weight, fold, w2, w3 = ctx.saved_tensors
        g = backward_native(ctx.kernel, grad_states, tuple(saved), kv_state, context_weight, fold, w2, w3, ctx.window,
                            ctx.dtau)
        d_kv_state = None
        if need[6]:
            d_kv_state = states[:-1].reshape(-1, 4).t() @ g.d_kv.reshape(-1, g.d_kv.shape[-1])
        grads = (g.d_q, g.d_kv, g.d_pre_face, g.d_pre_frame, g.d_context, g.d_context_weight, d_kv_state, g.d_fold,
                 g.d_w2, g.d_b2, g.d_w3, g.d_rate.sum((0, 1)))
        return (*(d if wanted else None for d, wanted in zip(grads, need)), None, None, None, None)


def _check_inputs(q_frames: Tensor, kv_frames: Tensor, pre_face: Tensor, pre_frame: Tensor, context: Tensor,
                  context_weight: Tensor, kv_state: Tensor, fold: Tensor, w2: Tensor, b2: Tensor, w3: Tensor,
                  b3: Tensor) -> None:
    """``ValueError`` unless the inputs have the shapes and the dtype the C code reads (it reads raw rows)."""
    num_frames, num_faces, heads, head_dim = q_frames.shape
    width, hidden = heads * head_dim, pre_face.shape[-1]
    expected = {"kv_frames": (kv_frames, (num_frames - 1, num_faces, 2 * width)),
                "pre_face": (pre_face, (num_faces, hidden)), "pre_frame": (pre_frame, (num_frames - 1, hidden)),
                "context": (context, (num_frames - 1, num_faces, width)),
                "context_weight": (context_weight, (hidden, width)),
                "kv_state": (kv_state, (4, 2 * width)), "fold": (fold, (width, hidden)), "w2": (w2, (hidden, hidden)),
                "b2": (b2, (hidden,)), "w3": (w3, (4, hidden)), "b3": (b3, (4,))}
    for name, (t, shape) in expected.items():
        if tuple(t.shape) != shape or t.dtype != q_frames.dtype or t.device != q_frames.device:
            raise ValueError(f"euler_integrate: {name} must be {shape} {q_frames.dtype} on {q_frames.device}, "
                             f"got {tuple(t.shape)} {t.dtype} on {t.device}")


def _plain(t: Tensor) -> Tensor:
    """``t`` without its graph, C-contiguous (the C code reads raw rows)."""
    return t.detach().contiguous()
