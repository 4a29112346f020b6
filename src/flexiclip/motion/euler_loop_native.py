"""The Euler loop of :mod:`flexiclip.motion.euler_integration` as one C pass (:mod:`flexiclip.native.euler_loop`).

The loop is sequential in time but not across faces: each face's ODE is its own (the
temporal attention looks at the face's own earlier tokens), and only the weights are
shared. The C code runs each step block of faces by block of faces, every part of the step
(the token, the attention, ``f_R``'s three layers, the Euler update) on a block's rows while
they are in cache, with the BLAS's register blocking for the products. The tokens' and
``f_R``'s first layer's context terms come in their parts and are summed there too. The
backward runs the loop reversed the same way and adds up, one block at a time, the weight
gradients (``kv_state``, ``C^P``'s, ``fold``, ``w2``, ``b2``, ``w3``) and those of the parts.
Before it, the products were torch's, each over all ``F``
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


def forward_native(kernel: EulerLoopKernel, q_frames: Tensor, kv_face: Tensor, kv_frame: Tensor, pre_face: Tensor,
                   pre_frame: Tensor, context: Tensor, context_weight: Tensor, kv_state: Tensor, fold: Tensor,
                   w2: Tensor, b2: Tensor, w3: Tensor, b3: Tensor, window: int,
                   dtau: float) -> tuple[Tensor, tuple[Tensor, ...]]:
    """``(states (N, F, 4), saved)``: the loop forward, and what :func:`backward_native` needs.

    The tokens' ``J^R``-free part (``kv_face``, ``kv_frame``:
    :class:`~flexiclip.motion.euler_integration.TokenParts`) and ``f_R``'s first layer without
    ``C^R`` (``pre_face``, ``pre_frame``, ``context``, ``context_weight``:
    :class:`~flexiclip.motion.euler_integration.FirstLayer`) come in their parts and are summed
    inside the loop, block by block.
    """
    num_frames, num_faces, heads, head_dim = q_frames.shape
    _check_inputs(q_frames, kv_face, kv_frame, pre_face, pre_frame, context, context_weight, kv_state, fold, w2, b2,
                  w3, b3)
    q = _plain(q_frames)
    ctx = _plain(context)
    hidden = pre_face.shape[-1]
    kv = q.new_empty(num_frames - 1, num_faces, kv_face.shape[-1])
    h1 = q.new_empty(num_frames - 1, num_faces, hidden)
    mixed = q.new_empty(num_frames - 1, num_faces, heads * head_dim)
    h2 = torch.empty_like(h1)
    weights = q.new_empty(num_frames - 1, num_faces, heads, window - 1)
    states = q.new_empty(num_frames, num_faces, 4)
    kernel.forward(q, _plain(kv_face), _plain(kv_frame), kv, _plain(pre_face), _plain(pre_frame), ctx,
                   _plain(context_weight), h1, _plain(kv_state), _plain(fold), _plain(w2), _plain(b2), _plain(w3),
                   _plain(b3), window, dtau, mixed, h2, weights, states)
    return states, (states, q, kv, ctx, mixed, h1, h2, weights)


class NativeGrads(NamedTuple):
    """What :func:`backward_native` returns: the data gradients and the loop's weight gradients."""

    d_q: Tensor  #: (N, F, H, d)
    d_kv_face: Tensor  #: (F, 2·H·d)
    d_kv_frame: Tensor  #: (N−1, 2·H·d)
    d_pre_face: Tensor  #: (F, hidden)
    d_pre_frame: Tensor  #: (N−1, hidden)
    d_context: Tensor  #: (N−1, F, K)
    d_context_weight: Tensor  #: (hidden, K)
    d_kv_state: Tensor  #: (4, 2·H·d)
    d_fold: Tensor  #: (H·d, hidden)
    d_w2: Tensor  #: (hidden, hidden)
    d_b2: Tensor  #: (hidden,)
    d_w3: Tensor  #: (4, hidden)
    d_b3: Tensor  #: (4,)


def backward_native(kernel: EulerLoopKernel, grad_states: Tensor, saved: tuple[Tensor, ...], kv_state: Tensor,
                    context_weight: Tensor, fold: Tensor, w2: Tensor, w3: Tensor, window: int,
                    dtau: float) -> NativeGrads:
    """The loop reversed: the gradient of every tensor input of :func:`forward_native` (but
    ``q_frames``' frame 0, which is zero), in :class:`NativeGrads`' order."""
    states, q, kv, ctx, mixed, h1, h2, weights = saved
    num_frames, num_faces = q.shape[:2]
    hidden, token = h1.shape[-1], kv.shape[-1]
    # every row of these is written by the C loop: no zeroing pass
    d_q, d_ctx = torch.empty_like(q), torch.empty_like(ctx)
    d_rate = q.new_empty(num_frames - 1, num_faces, 4)
    # added into: the faces' terms (over the frames) and the weights' (over everything); the
    # frames' terms, summed over every face, and b2's in float64
    d_kv_face, d_pre_face = q.new_zeros(num_faces, token), q.new_zeros(num_faces, hidden)
    d_kv_frame = torch.zeros(num_frames - 1, token, dtype=torch.float64)
    d_pre_frame = torch.zeros(num_frames - 1, hidden, dtype=torch.float64)
    d_kvs, d_ws = kv_state.new_zeros(kv_state.shape), context_weight.new_zeros(context_weight.shape)
    d_fold, d_w2, d_w3 = fold.new_zeros(fold.shape), w2.new_zeros(w2.shape), w3.new_zeros(w3.shape)
    d_b2 = torch.zeros(hidden, dtype=torch.float64)
    kernel.backward(_plain(grad_states), states, q, kv, ctx, mixed, h1, h2, weights, _plain(kv_state),
                    _plain(context_weight), _plain(fold), _plain(w2), _plain(w3), window, dtau, d_q, d_kv_face,
                    d_kv_frame, d_kvs, d_ctx, d_pre_face, d_pre_frame, d_ws, d_fold, d_w2, d_b2, d_w3, d_rate)
    real = q.dtype
    return NativeGrads(d_q, d_kv_face, d_kv_frame.to(real), d_pre_face, d_pre_frame.to(real), d_ctx, d_ws, d_kvs,
                       d_fold, d_w2, d_b2.to(real), d_w3, d_rate.sum((0, 1)))


class EulerLoopNative(torch.autograd.Function):
    """The loop in C as one autograd node: forward :func:`forward_native`, backward :func:`backward_native`."""

    @staticmethod
    def forward(ctx: FunctionCtx, q_frames: Tensor, kv_face: Tensor, kv_frame: Tensor, pre_face: Tensor,
                pre_frame: Tensor, context: Tensor, context_weight: Tensor, kv_state: Tensor, fold: Tensor, w2: Tensor,
                b2: Tensor, w3: Tensor, b3: Tensor, window: int, dtau: float, kernel: EulerLoopKernel) -> Tensor:
        ctx.window, ctx.dtau, ctx.kernel = window, dtau, kernel  # type: ignore[attr-defined]
        states, saved = forward_native(kernel, q_frames, kv_face, kv_frame, pre_face, pre_frame, context,
                                       context_weight, kv_state, fold, w2, b2, w3, b3, window, dtau)
        ctx.save_for_backward(*saved, kv_state, context_weight, fold, w2, w3)
        return states

    @staticmethod
    def backward(ctx: Any, grad_states: Tensor) -> tuple[Tensor | None, ...]:
        *saved, kv_state, context_weight, fold, w2, w3 = ctx.saved_tensors
        g = backward_native(ctx.kernel, grad_states, tuple(saved), kv_state, context_weight, fold, w2, w3, ctx.window,
                            ctx.dtau)
        grads = (g.d_q, g.d_kv_face, g.d_kv_frame, g.d_pre_face, g.d_pre_frame, g.d_context, g.d_context_weight,
                 g.d_kv_state, g.d_fold, g.d_w2, g.d_b2, g.d_w3, g.d_b3)
        return (*(d if wanted else None for d, wanted in zip(grads, ctx.needs_input_grad)), None, None, None)


def _check_inputs(q_frames: Tensor, kv_face: Tensor, kv_frame: Tensor, pre_face: Tensor, pre_frame: Tensor,
                  context: Tensor, context_weight: Tensor, kv_state: Tensor, fold: Tensor, w2: Tensor, b2: Tensor,
                  w3: Tensor, b3: Tensor) -> None:
    """``ValueError`` unless the inputs have the shapes and the dtype the C code reads (it reads raw rows)."""
    num_frames, num_faces, heads, head_dim = q_frames.shape
    width, hidden = heads * head_dim, pre_face.shape[-1]
    expected = {"kv_face": (kv_face, (num_faces, 2 * width)), "kv_frame": (kv_frame, (num_frames - 1, 2 * width)),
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
