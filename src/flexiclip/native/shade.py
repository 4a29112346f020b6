"""ctypes binding of ``shade.c``: the renderer's texture reads and scatter, forward and backward.

:func:`shade_kernel` returns the loaded library for a dtype (float32 or float64 on the
CPU, a C compiler on ``PATH``) or ``None``; :mod:`flexiclip.render.span_shading` wraps
it in an autograd function.
"""

from __future__ import annotations

import ctypes

import torch
from torch import Tensor

from flexiclip.native.binding import ADDRESS, I64, bound, c_function, ptr

__all__ = ["ShadeKernel", "shade_kernel"]


class ShadeKernel:
    """``shade_forward`` and ``shade_backward`` of one precision (see ``shade.c``)."""

    def __init__(self, lib: ctypes.CDLL, real: type[ctypes.c_float] | type[ctypes.c_double]) -> None:
        head = [I64] * 4 + [real, real, I64]
        self._forward = c_function(lib, "shade_forward", head + [ADDRESS] * 9)
        self._backward = c_function(lib, "shade_backward", head + [ADDRESS] * 10)

    def forward(self, spans: tuple[Tensor, ...], base: Tensor, grid: Tensor, atlas: Tensor, k: float,
                inv_ss2: float, cstride: int, out: Tensor) -> None:
        """Add every sample's texture read into ``out`` (flat, contiguous) in place.

        ``spans`` is ``(span_tri, span_row, span_c0, span_len, span_start)``; ``base``
        ``(S,)`` the flat index of each sample's channel 0 (``< 0``: skipped); ``grid``
        ``(6, T)``; ``atlas`` ``(Ha, Wa, 4)`` (both contiguous).
        """
        ha, wa, _ = atlas.shape
        self._forward(spans[0].shape[0], grid.shape[1], ha, wa, k, inv_ss2, cstride, *(ptr(t) for t in spans),
                      ptr(base), ptr(grid), ptr(atlas), ptr(out))

    def backward(self, spans: tuple[Tensor, ...], base: Tensor, grid: Tensor, atlas: Tensor, k: float,
                 inv_ss2: float, cstride: int, d_out: Tensor) -> Tensor:
        """``(6, T)`` gradient of the maps ``grid`` from ``d_out`` (the flat output's gradient)."""
        ha, wa, _ = atlas.shape
        d_grid = torch.zeros_like(grid)
        self._backward(spans[0].shape[0], grid.shape[1], ha, wa, k, inv_ss2, cstride, *(ptr(t) for t in spans),
                       ptr(base), ptr(grid), ptr(atlas), ptr(d_out), ptr(d_grid))
        return d_grid


def shade_kernel(dtype: torch.dtype, device: torch.device) -> ShadeKernel | None:
    """The kernel for ``dtype`` on ``device``, or ``None`` where it cannot run."""
    return bound("shade", dtype, device, ShadeKernel)
