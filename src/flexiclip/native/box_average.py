"""ctypes binding of ``box_average.c``: values at cells box-averaged into a coarse grid, and back.

:func:`box_kernel` returns a :class:`BoxKernel` for float32 or float64 on the CPU (a C
compiler on ``PATH``), else ``None``; :mod:`flexiclip.guidance.cell_pyramid` wraps it in an
autograd function.
"""

from __future__ import annotations

import ctypes
from functools import lru_cache

import torch
from torch import Tensor

from flexiclip.native.compile import load_kernel

__all__ = ["BoxKernel", "box_kernel"]

_REALS = {torch.float32: "float32", torch.float64: "float64"}


def _ptr(t: Tensor) -> ctypes.c_void_p:
    return ctypes.c_void_p(t.data_ptr())


class BoxKernel:
    """``box_forward`` and ``box_backward`` of one precision."""

    def __init__(self, lib: ctypes.CDLL) -> None:
        i64, ptr = ctypes.c_int64, ctypes.c_void_p
        self._forward, self._backward = lib.box_forward, lib.box_backward
        self._forward.argtypes = self._backward.argtypes = [i64] * 8 + [ptr] * 3
        self._forward.restype = self._backward.restype = None

    def forward(self, cells: Tensor, values: Tensor, frames: int, height: int, width: int, factor: int) -> Tensor:
        """``(C, n·h·w)`` box averages of ``values (C, P)`` at ``cells (P,)`` (both contiguous)."""
        h, w = -(-height // factor), -(-width // factor)
        coarse = values.new_zeros(values.shape[0], frames * h * w)
        self._forward(values.shape[1], values.shape[0], height, width, factor, h, w, coarse.shape[1], _ptr(cells),
                      _ptr(values), _ptr(coarse))
        return coarse

    def backward(self, cells: Tensor, d_coarse: Tensor, num_values: int, height: int, width: int,
                 factor: int) -> Tensor:
        """``(C, P)`` gradient of the values from ``d_coarse (C, n·h·w)`` (contiguous)."""
        h, w = -(-height // factor), -(-width // factor)
        d_values = d_coarse.new_zeros(d_coarse.shape[0], num_values)
        self._backward(num_values, d_coarse.shape[0], height, width, factor, h, w, d_coarse.shape[1], _ptr(cells),
                       _ptr(d_coarse), _ptr(d_values))
        return d_values


def box_kernel(dtype: torch.dtype, device: torch.device) -> BoxKernel | None:
    """The kernel for ``dtype`` on ``device``, or ``None`` where it cannot run."""
    if device.type != "cpu" or dtype not in _REALS:
        return None
    lib = load_kernel("box_average", _REALS[dtype])
    return None if lib is None else _kernel(lib)


@lru_cache(maxsize=4)
def _kernel(lib: ctypes.CDLL) -> BoxKernel:
    return BoxKernel(lib)
