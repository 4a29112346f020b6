"""ctypes binding of ``euler_steps.c``: the attention and SiLU passes of one Euler step.

:func:`euler_steps_kernel` returns an :class:`EulerSteps` for float32 or float64 on the CPU
(a C compiler on ``PATH``), else ``None``. Every tensor passed is C-contiguous, in the
shapes of ``euler_steps.c``; results are written into the tensors given.
"""

from __future__ import annotations

import ctypes

import torch
from torch import Tensor

from flexiclip.native.binding import ADDRESS, I64, bound, c_function, ptr

__all__ = ["MAX_LAGS", "EulerSteps", "euler_steps_kernel"]

#: The C code's bound on ``W − 1`` (its stack buffers).
MAX_LAGS = 64


class EulerSteps:
    """The functions of ``euler_steps.c`` for one precision."""

    def __init__(self, lib: ctypes.CDLL, _real: object = None) -> None:
        self._attend = c_function(lib, "attend_forward", [I64] * 5 + [ADDRESS] * 4)
        self._attend_back = c_function(lib, "attend_backward", [I64] * 6 + [ADDRESS] * 6)
        self._silu = c_function(lib, "silu_forward", [I64] + [ADDRESS] * 3)
        self._silu_back = c_function(lib, "silu_backward", [I64] + [ADDRESS] * 4)
        self._silu_back_sum = c_function(lib, "silu_backward_sum", [I64] * 2 + [ADDRESS] * 5)

    def attend(self, q: Tensor, tokens: Tensor, mixed: Tensor, weights: Tensor) -> None:
        """``mixed (F, H·d)`` and ``weights (F, H, L)`` of queries ``q (F, H, d)`` over ``tokens (w, F, 2, H, d)``."""
        f, h, d = q.shape
        self._attend(f, h, d, weights.shape[-1], tokens.shape[0], ptr(q), ptr(tokens), ptr(mixed), ptr(weights))

    def attend_backward(self, q: Tensor, tokens: Tensor, weights: Tensor, d_mixed: Tensor, d_tokens: Tensor,
                        d_q: Tensor, fresh: int = 0) -> None:
        """Add the tokens' gradient into ``d_tokens`` (like ``tokens``), but write it for the first
        ``fresh`` tokens (whatever ``d_tokens`` held there); write the queries' into ``d_q``."""
        f, h, d = q.shape
        self._attend_back(f, h, d, weights.shape[-1], tokens.shape[0], fresh, ptr(q), ptr(tokens), ptr(weights),
                          ptr(d_mixed), ptr(d_tokens), ptr(d_q))

    def silu(self, h: Tensor, out: Tensor, sig: Tensor) -> Tensor:
        """``out = SiLU(h)``, ``sig = sigmoid(h)``; returns ``out``."""
        self._silu(h.numel(), ptr(h), ptr(out), ptr(sig))
        return out

    def silu_backward_sum(self, grad: Tensor, h: Tensor, sig: Tensor, out: Tensor, col_sum: Tensor) -> Tensor:
        """:meth:`silu_backward` of ``(R, C)`` tensors, adding each column's sum into ``col_sum`` (``(C,)`` float64)."""
        rows, cols = h.shape
        if col_sum.shape != (cols,) or col_sum.dtype != torch.float64 or not col_sum.is_contiguous():
            raise ValueError(f"silu_backward_sum: col_sum must be ({cols},) float64")
        self._silu_back_sum(rows, cols, ptr(grad), ptr(h), ptr(sig), ptr(out), ptr(col_sum))
        return out

    def silu_backward(self, grad: Tensor, h: Tensor, sig: Tensor, out: Tensor) -> Tensor:
        """``out = grad · SiLU'(h)`` from the saved ``sig``; returns ``out``."""
        self._silu_back(h.numel(), ptr(grad), ptr(h), ptr(sig), ptr(out))
        return out


def euler_steps_kernel(dtype: torch.dtype, device: torch.device, window: int) -> EulerSteps | None:
    """The kernel for ``dtype`` on ``device`` and window ``W``, or ``None`` where it cannot run."""
    return bound("euler_steps", dtype, device, EulerSteps) if 1 <= window - 1 <= MAX_LAGS else None
