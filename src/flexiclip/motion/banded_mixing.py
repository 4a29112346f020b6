"""Causal attention over a band of frames: each frame's query mixes the values of the last ``W``.

:func:`banded_mix` is the attention core of
:func:`~flexiclip.motion.window_attention.banded_attention` (scores, masked softmax,
weighted sum) without the projections. On the CPU it runs the C kernel of
:mod:`flexiclip.native.banded_attention`, with a hand-written backward, touching only the
``W`` tokens of each query; elsewhere (or with ``backend="torch"``) two batched matrix
products over all ``N × N`` frame pairs and a masked softmax.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import Tensor
from torch.autograd.function import FunctionCtx

from flexiclip.native.banded_attention import BandedKernel, banded_kernel
from flexiclip.native.binding import check_backend, native_missing

__all__ = ["banded_mix"]


class _BandedMix(torch.autograd.Function):
    @staticmethod
    def forward(ctx: FunctionCtx, q: Tensor, k: Tensor, v: Tensor, window: int, kernel: BandedKernel) -> Tensor:
        q, k, v = q.contiguous(), k.contiguous(), v.contiguous()
        out, weights = kernel.forward(q, k, v, window)
        ctx.save_for_backward(q, k, v, weights)
        ctx.kernel = kernel  # type: ignore[attr-defined]
        return out

    @staticmethod
    def backward(ctx: Any, d_out: Tensor) -> tuple[Tensor | None, ...]:
        q, k, v, weights = ctx.saved_tensors
        d_q, d_k, d_v = ctx.kernel.backward(q, k, v, weights, d_out.contiguous())
        return d_q, d_k, d_v, None, None


def _mix_torch(q: Tensor, k: Tensor, v: Tensor, window: int) -> Tensor:
    num_frames = q.shape[0]
    qh, kh, vh = (x.permute(1, 2, 0, 3) for x in (q, k, v))  # (F, H, N, d)
    frames = torch.arange(num_frames, device=q.device)
    lag = frames[:, None] - frames[None, :]
    outside = (lag < 0) | (lag >= window)  # (N, N): frame s is not in frame t's window
    weights = torch.softmax((qh @ kh.transpose(-1, -2)).masked_fill(outside, float("-inf")), dim=-1)
    return (weights @ vh).permute(2, 0, 1, 3)  # (N, F, H, d)


def banded_mix(q: Tensor, k: Tensor, v: Tensor, window: int, backend: str = "auto") -> Tensor:
    """``out[t] = Σ_s softmax_s(⟨q_t, k_s⟩) v_s`` over ``s = max(0, t − W + 1) … t``, per face and head.

    Parameters
    ----------
    q : Tensor
        ``(N, F, H, d)`` queries of ``N`` frames, ``F`` faces, ``H`` heads, already scaled
        (by ``1/sqrt(d)``).
    k, v : Tensor
        ``(N, F, H, d)`` keys and values.
    window : int
        ``W ≥ 1`` frames seen by each query (the current one included).
    backend : str
        ``auto`` (default): the C kernel where it runs, else torch; ``native`` (or
        ``RuntimeError``); ``torch``. Both give the same values and gradients to rounding.

    Returns
    -------
    Tensor
        ``(N, F, H, d)``, differentiable in ``q``, ``k`` and ``v``.
    """
    check_backend(backend)
    kernel = None if backend == "torch" else banded_kernel(q.dtype, q.device, window)
    if kernel is None:
        native_missing(backend, "attention kernel", f"{q.dtype} on {q.device}, window {window}")
        return _mix_torch(q, k, v, window)
    apply: Callable[..., Tensor] = _BandedMix.apply
    return apply(q, k, v, window, kernel)
