"""ctypes binding of ``composite.c``: premultiplied RGBA over the background, and its backward.

:func:`composite_kernel` returns a :class:`CompositeKernel` for float32 or float64 on the CPU
(a C compiler on ``PATH``), else ``None``; :mod:`flexiclip.render.composite` wraps it in an
autograd function.
"""

from __future__ import annotations

import ctypes

import torch
from torch import Tensor

from flexiclip.native.binding import ADDRESS, I64, bound, c_function, ptr

__all__ = ["CompositeKernel", "composite_kernel"]

#: The torch code's roundings: no fused multiply-adds.
_FLAGS = ("-ffp-contract=off",)


class CompositeKernel:
    """``composite_forward`` and ``composite_backward`` of one precision."""

    def __init__(self, lib: ctypes.CDLL, _real: object = None) -> None:
        self._forward = c_function(lib, "composite_forward", [I64] * 2 + [ADDRESS] * 4)
        self._backward = c_function(lib, "composite_backward", [I64] * 2 + [ADDRESS] * 5)

    def forward(self, prem: Tensor, bg: Tensor) -> tuple[Tensor, Tensor]:
        """``rgb (n, 3, H, W)`` and ``alpha (n, 1, H, W)`` of ``prem (n, 4, H, W)`` over ``bg (3,)`` (contiguous)."""
        n, _, height, width = prem.shape
        rgb, alpha = prem.new_empty(n, 3, height, width), prem.new_empty(n, 1, height, width)
        self._forward(n, height * width, ptr(prem), ptr(bg), ptr(rgb), ptr(alpha))
        return rgb, alpha

    def backward(self, prem: Tensor, bg: Tensor, g_rgb: Tensor | None, g_alpha: Tensor | None) -> Tensor:
        """``(n, 4, H, W)`` gradient of ``prem`` from those of ``rgb`` and ``alpha`` (contiguous, or ``None``)."""
        n, _, height, width = prem.shape
        d_prem = torch.empty_like(prem)
        self._backward(n, height * width, ptr(prem), ptr(bg), None if g_rgb is None else ptr(g_rgb),
                       None if g_alpha is None else ptr(g_alpha), ptr(d_prem))
        return d_prem


def composite_kernel(dtype: torch.dtype, device: torch.device) -> CompositeKernel | None:
    """The kernel for ``dtype`` on ``device``, or ``None`` where it cannot run."""
    return bound("composite", dtype, device, CompositeKernel, _FLAGS)
