"""ctypes binding of ``banded_attention.c``: causal attention over a band of frames.

:func:`banded_kernel` returns a :class:`BandedKernel` for float32 or float64 on the CPU
(a C compiler on ``PATH``), else ``None``; :mod:`flexiclip.motion.banded_mixing` wraps it
in an autograd function.
"""

from __future__ import annotations

import ctypes

import torch
from torch import Tensor

from flexiclip.native.binding import ADDRESS, I64, bound, c_function, ptr

__all__ = ["MAX_WINDOW", "BandedKernel", "banded_kernel"]

#: The C code's bound on the window (its stack buffers).
MAX_WINDOW = 64


class BandedKernel:
    """``banded_forward`` and ``banded_backward`` of one precision (see ``banded_attention.c``)."""

    def __init__(self, lib: ctypes.CDLL, _real: object = None) -> None:
        self._forward = c_function(lib, "banded_forward", [I64] * 7 + [ADDRESS] * 5)
        self._backward = c_function(lib, "banded_backward", [I64] * 7 + [ADDRESS] * 8)

    def forward(self, q: Tensor, k: Tensor, v: Tensor, window: int) -> tuple[Tensor, Tensor]:
        """``(out, weights)``: ``(N, F, H, d)`` mixed values and ``(N, F, H, W)`` softmax weights.

        ``q`` (scaled), ``k``, ``v`` are contiguous ``(N, F, H, d)``.
        """
        n, f, h, d = q.shape
        out, weights = torch.empty_like(q), q.new_empty(n, f, h, window)
        self._forward(n, f, h, d, window, 0, f, ptr(q), ptr(k), ptr(v), ptr(out), ptr(weights))
        return out, weights

    def backward(self, q: Tensor, k: Tensor, v: Tensor, weights: Tensor,
                 d_out: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """``(d_q, d_k, d_v)`` from the output's gradient ``d_out`` (contiguous, like ``q``)."""
        n, f, h, d = q.shape
        d_q, d_k, d_v = torch.empty_like(q), torch.zeros_like(k), torch.zeros_like(v)
        self._backward(n, f, h, d, weights.shape[-1], 0, f, ptr(q), ptr(k), ptr(v), ptr(weights), ptr(d_out),
                       ptr(d_q), ptr(d_k), ptr(d_v))
        return d_q, d_k, d_v


def banded_kernel(dtype: torch.dtype, device: torch.device, window: int) -> BandedKernel | None:
    """The kernel for ``dtype`` on ``device`` and this window, or ``None`` where it cannot run."""
    return bound("banded_attention", dtype, device, BandedKernel) if 1 <= window <= MAX_WINDOW else None
