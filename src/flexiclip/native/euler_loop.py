"""ctypes binding of ``euler_loop.c``: the temporal module's whole Euler loop, face block by face block.

:func:`euler_loop_kernel` returns an :class:`EulerLoopKernel` for float32 or float64 on the CPU
(a C compiler on ``PATH``), else ``None``. The C code is built once per precision and set of
sizes (``-DHID``, ``-DKD``, ``-DNH``: its rows' accumulators then stay in registers). Every
tensor passed is C-contiguous, in the shapes of ``euler_loop.c``; results are written into
the tensors given.
"""

from __future__ import annotations

import ctypes

import torch
from torch import Tensor

from flexiclip.native.binding import ADDRESS, I64, bound, c_function, ptr

__all__ = ["MAX_LAGS", "MAX_WIDTH", "EulerLoopKernel", "euler_loop_kernel"]

#: The C code's bound on ``W − 1`` (its stack buffers).
MAX_LAGS = 64
#: The largest ``hidden`` and ``key_dim`` it is built for (a block's rows are on the stack).
MAX_WIDTH = 512


class EulerLoopKernel:
    """``euler_forward`` and ``euler_backward`` of one precision and set of sizes."""

    def __init__(self, lib: ctypes.CDLL, real: object) -> None:
        self._forward = c_function(lib, "euler_forward", [I64] * 3 + [real] + [ADDRESS] * 19)
        self._backward = c_function(lib, "euler_backward", [I64] * 3 + [real] + [ADDRESS] * 29)

    def forward(self, q: Tensor, kv_face: Tensor, kv_frame: Tensor, kv: Tensor, pre_face: Tensor, pre_frame: Tensor,
                ctx: Tensor, ws: Tensor, h1: Tensor, kv_state: Tensor, fold: Tensor, w2: Tensor, b2: Tensor,
                w3: Tensor, b3: Tensor, window: int, dtau: float, mixed: Tensor, h2: Tensor, weights: Tensor,
                states: Tensor) -> None:
        """Run the loop. ``kv`` ``(N−1, F, 2·K)`` (the tokens: ``kv_face[f] + kv_frame[t]`` and the
        state's term), ``h1`` ``(N−1, F, hidden)`` (``pre_face[f] + pre_frame[t−1] + ctx[t−1, f] · wsᵀ``
        and C^R's term), ``mixed`` ``(N−1, F, K)``, ``h2`` ``(N−1, F, hidden)``, ``weights``
        ``(N−1, F, H, W−1)`` and ``states`` ``(N, F, 4)`` are written. ``kv_face`` is ``(F, 2·K)``,
        ``kv_frame`` ``(N−1, 2·K)``, ``pre_face`` ``(F, hidden)``, ``pre_frame`` ``(N−1, hidden)``,
        ``ctx`` ``(N−1, F, K)`` and ``ws`` ``(hidden, K)``."""
        n, f = q.shape[:2]
        w2_t, ws_t = w2.t().contiguous(), ws.t().contiguous()
        self._forward(n, f, window, dtau, ptr(q), ptr(kv_face), ptr(kv_frame), ptr(kv), ptr(pre_face), ptr(pre_frame),
                      ptr(ctx), ptr(ws_t), ptr(h1), ptr(kv_state), ptr(fold), ptr(w2_t), ptr(b2), ptr(w3), ptr(b3),
                      ptr(mixed), ptr(h2), ptr(weights), ptr(states))

    def backward(self, grad_states: Tensor, states: Tensor, q: Tensor, kv: Tensor, ctx: Tensor, mixed: Tensor,
                 h1: Tensor, h2: Tensor, weights: Tensor, kv_state: Tensor, ws: Tensor, fold: Tensor, w2: Tensor,
                 w3: Tensor, window: int, dtau: float, d_q: Tensor, d_kv_face: Tensor, d_kv_frame: Tensor,
                 d_kv_state: Tensor, d_ctx: Tensor, d_pre_face: Tensor, d_pre_frame: Tensor, d_ws: Tensor,
                 d_fold: Tensor, d_w2: Tensor, d_b2: Tensor, d_w3: Tensor, d_rate: Tensor) -> None:
        """The loop reversed: ``d_q``, ``d_ctx`` and ``d_rate`` are written (their shapes are ``q``'s,
        ``ctx``'s and ``(N−1, F, 4)``); the tokens' parts' ``d_kv_face`` and ``d_kv_frame`` (float64),
        the first layer's ``d_pre_face`` and ``d_pre_frame`` (float64) and the weights' gradients
        ``d_kv_state``, ``d_ws``, ``d_fold``, ``d_w2``, ``d_w3`` and ``d_b2`` (float64) are added into."""
        for name, t in (("d_b2", d_b2), ("d_pre_frame", d_pre_frame), ("d_kv_frame", d_kv_frame)):
            if t.dtype != torch.float64 or not t.is_contiguous():
                raise ValueError(f"euler_loop: {name} must be a contiguous float64 tensor")
        n, f = q.shape[:2]
        fold_t = fold.t().contiguous()
        gx = q.new_empty(f, 4)  # the states' gradients of the step, face by face
        d_kv = torch.empty_like(kv)  # the tokens' gradients, gathered over the steps that see them
        self._backward(n, f, window, dtau, ptr(grad_states), ptr(states), ptr(q), ptr(kv), ptr(ctx), ptr(mixed),
                       ptr(h1), ptr(h2), ptr(weights), ptr(kv_state), ptr(ws), ptr(fold_t), ptr(w2), ptr(w3),
                       ptr(d_q), ptr(d_kv), ptr(d_kv_face), ptr(d_kv_frame), ptr(d_kv_state), ptr(d_ctx),
                       ptr(d_pre_face), ptr(d_pre_frame), ptr(d_ws), ptr(d_fold), ptr(d_w2), ptr(d_b2), ptr(d_w3),
                       ptr(d_rate), ptr(gx))


def euler_loop_kernel(dtype: torch.dtype, device: torch.device, window: int, hidden: int, key_dim: int,
                      heads: int) -> EulerLoopKernel | None:
    """The kernel for ``dtype`` on ``device`` and these sizes, or ``None`` where it cannot run.

    ``hidden`` is ``f_R``'s width, ``key_dim`` the attention's (``H·d``), ``heads`` ``H``.
    """
    if not (1 <= window - 1 <= MAX_LAGS and heads >= 1 and key_dim % heads == 0
            and 0 < hidden <= MAX_WIDTH and 0 < key_dim <= MAX_WIDTH):
        return None
    flags = (f"-DHID={int(hidden)}", f"-DKD={int(key_dim)}", f"-DNH={int(heads)}")
    return bound("euler_loop", dtype, device, EulerLoopKernel, extra_flags=flags)
