"""ctypes binding of ``box_average.c``: values at cells box-averaged into a coarse grid, and back.

:func:`box_kernel` returns a :class:`BoxKernel` for float32 or float64 on the CPU (a C
compiler on ``PATH``), else ``None``; :mod:`flexiclip.guidance.cell_pyramid` wraps it in an
autograd function.
"""

from __future__ import annotations

import ctypes

import torch
from torch import Tensor

from flexiclip.native.binding import ADDRESS, I64, bound, c_function, ptr

__all__ = ["BoxKernel", "box_kernel"]


class BoxKernel:
    """``box_forward`` and ``box_backward`` of one precision."""

    def __init__(self, lib: ctypes.CDLL, _real: object = None) -> None:
        self._forward, self._backward = (c_function(lib, name, [I64] * 8 + [ADDRESS] * 3)
                                         for name in ("box_forward", "box_backward"))

    def forward(self, cells: Tensor, values: Tensor, frames: int, height: int, width: int, factor: int) -> Tensor:
        """``(C, n·h·w)`` box averages of ``values (C, P)`` at ``cells (P,)`` (both contiguous)."""
        h, w = -(-height // factor), -(-width // factor)
        coarse = values.new_zeros(values.shape[0], frames * h * w)
        self._forward(values.shape[1], values.shape[0], height, width, factor, h, w, coarse.shape[1], ptr(cells),
                      ptr(values), ptr(coarse))
        return coarse

    def backward(self, cells: Tensor, d_coarse: Tensor, num_values: int, height: int, width: int,
                 factor: int) -> Tensor:
        """``(C, P)`` gradient of the values from ``d_coarse (C, n·h·w)`` (contiguous)."""
        h, w = -(-height // factor), -(-width // factor)
        d_values = d_coarse.new_zeros(d_coarse.shape[0], num_values)
        self._backward(num_values, d_coarse.shape[0], height, width, factor, h, w, d_coarse.shape[1], ptr(cells),
                       ptr(d_coarse), ptr(d_values))
        return d_values


def box_kernel(dtype: torch.dtype, device: torch.device) -> BoxKernel | None:
    """The kernel for ``dtype`` on ``device``, or ``None`` where it cannot run."""
    return bound("box_average", dtype, device, BoxKernel)
