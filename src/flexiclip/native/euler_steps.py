"""ctypes binding of ``euler_steps.c``: the attention and SiLU passes of one Euler step.

:func:`euler_steps_kernel` returns an :class:`EulerSteps` for float32 or float64 on the CPU
(a C compiler on ``PATH``), else ``None``. Every tensor passed is C-contiguous, in the
shapes of ``euler_steps.c``; results are written into the tensors given.
"""

from __future__ import annotations

import ctypes
from functools import lru_cache

import torch
from torch import Tensor

from flexiclip.native.compile import load_kernel

__all__ = ["MAX_LAGS", "EulerSteps", "euler_steps_kernel"]

#: The C code's bound on ``W − 1`` (its stack buffers).
MAX_LAGS = 64
_REALS = {torch.float32: "float32", torch.float64: "float64"}


def _ptr(t: Tensor) -> ctypes.c_void_p:
    return ctypes.c_void_p(t.data_ptr())


class EulerSteps:
    """The four functions of ``euler_steps.c`` for one precision."""

    def __init__(self, lib: ctypes.CDLL) -> None:
        i64, ptr = ctypes.c_int64, ctypes.c_void_p
        self._attend, self._attend_back = lib.attend_forward, lib.attend_backward
        self._silu, self._silu_back = lib.silu_forward, lib.silu_backward
        self._attend.argtypes = [i64] * 5 + [ptr] * 4
        self._attend_back.argtypes = [i64] * 5 + [ptr] * 6
        self._silu.argtypes = [i64] + [ptr] * 3
        self._silu_back.argtypes = [i64] + [ptr] * 4
        for fn in (self._attend, self._attend_back, self._silu, self._silu_back):
            fn.restype = None

    def attend(self, q: Tensor, tokens: Tensor, mixed: Tensor, weights: Tensor) -> None:
        """``mixed (F, H·d)`` and ``weights (F, H, L)`` of queries ``q (F, H, d)`` over ``tokens (w, F, 2, H, d)``."""
        f, h, d = q.shape
        self._attend(f, h, d, weights.shape[-1], tokens.shape[0], _ptr(q), _ptr(tokens), _ptr(mixed), _ptr(weights))

    def attend_backward(self, q: Tensor, tokens: Tensor, weights: Tensor, d_mixed: Tensor, d_tokens: Tensor,
                        d_q: Tensor) -> None:
        """Add the tokens' gradient into ``d_tokens`` (like ``tokens``); write the queries' into ``d_q``."""
        f, h, d = q.shape
        self._attend_back(f, h, d, weights.shape[-1], tokens.shape[0], _ptr(q), _ptr(tokens), _ptr(weights),
                          _ptr(d_mixed), _ptr(d_tokens), _ptr(d_q))

    def silu(self, h: Tensor, out: Tensor, sig: Tensor) -> Tensor:
        """``out = SiLU(h)``, ``sig = sigmoid(h)``; returns ``out``."""
        self._silu(h.numel(), _ptr(h), _ptr(out), _ptr(sig))
        return out

    def silu_backward(self, grad: Tensor, h: Tensor, sig: Tensor, out: Tensor) -> Tensor:
        """``out = grad · SiLU'(h)`` from the saved ``sig``; returns ``out``."""
        self._silu_back(h.numel(), _ptr(grad), _ptr(h), _ptr(sig), _ptr(out))
        return out


def euler_steps_kernel(dtype: torch.dtype, device: torch.device, window: int) -> EulerSteps | None:
    """The kernel for ``dtype`` on ``device`` and window ``W``, or ``None`` where it cannot run."""
    if device.type != "cpu" or dtype not in _REALS or not 1 <= window - 1 <= MAX_LAGS:
        return None
    lib = load_kernel("euler_steps", _REALS[dtype])
    return None if lib is None else _kernel(lib)


@lru_cache(maxsize=4)
def _kernel(lib: ctypes.CDLL) -> EulerSteps:
    return EulerSteps(lib)
