"""ctypes binding of ``box_average.c``: values at cells box-averaged into a coarse grid, and back;
the cell prior's residual, its squared norms and its box averages in one walk, and back.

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
    """``box_forward``, ``box_backward``, ``residual_forward`` and ``residual_backward`` of one precision."""

    def __init__(self, lib: ctypes.CDLL, real: type[ctypes.c_float] | type[ctypes.c_double]) -> None:
        self._forward, self._backward = (c_function(lib, name, [I64] * 8 + [ADDRESS] * 3, ctypes.c_int)
                                         for name in ("box_forward", "box_backward"))
        head = [I64] * 5 + [ADDRESS] * 5
        self._residual_forward = c_function(lib, "residual_forward", head + [I64] + [ADDRESS] * 4, ctypes.c_int)
        self._residual_backward = c_function(lib, "residual_backward", head + [ADDRESS] * 2 + [real, real, ADDRESS],
                                             ctypes.c_int)

    def forward(self, cells: Tensor, values: Tensor, frames: int, height: int, width: int, factor: int) -> Tensor:
        """``(C, n·h·w)`` box averages of ``values (C, P)`` at ``cells (P,)`` (both contiguous)."""
        h, w = -(-height // factor), -(-width // factor)
        coarse = values.new_zeros(values.shape[0], frames * h * w)
        _check(self._forward(values.shape[1], values.shape[0], height, width, factor, h, w, coarse.shape[1],
                             ptr(cells), ptr(values), ptr(coarse)))
        return coarse

    def backward(self, cells: Tensor, d_coarse: Tensor, num_values: int, height: int, width: int,
                 factor: int) -> Tensor:
        """``(C, P)`` gradient of the values from ``d_coarse (C, n·h·w)`` (contiguous)."""
        h, w = -(-height // factor), -(-width // factor)
        d_values = d_coarse.new_zeros(d_coarse.shape[0], num_values)
        _check(self._backward(num_values, d_coarse.shape[0], height, width, factor, h, w, d_coarse.shape[1],
                              ptr(cells), ptr(d_coarse), ptr(d_values)))
        return d_values


    def residual_forward(self, cells: Tensor, rgb: Tensor, target: Tensor, reference: Tensor | None, frames: int,
                         height: int, width: int, factors: tuple[int, ...]) -> tuple[Tensor, list[Tensor], Tensor]:
        """``r = rgb − target`` at ``cells`` and its sums: ``(2,)`` float64 ``[‖r‖², ‖rgb − reference‖²]``,
        the ``(C, n·h·w)`` box averages of ``r`` for each of ``factors``, and ``r`` ``(C, P)``.

        ``rgb`` and ``reference`` are ``(C, P)`` at the cells, ``target`` the whole ``(C, n·H·W)``
        channel-major video (all contiguous).
        """
        coarse = [rgb.new_zeros(rgb.shape[0], frames * (-(-height // f)) * (-(-width // f))) for f in factors]
        sums = torch.zeros(2, dtype=torch.float64)
        residual = torch.empty_like(rgb)
        tables = _level_tables(factors, coarse)  # alive through the call
        _check(self._residual_forward(cells.shape[0], rgb.shape[0], height, width, len(factors),
                                      *(ptr(t) for t in tables), ptr(cells), ptr(rgb), target.shape[1], ptr(target),
                                      None if reference is None else ptr(reference), ptr(residual), ptr(sums)))
        return sums, coarse, residual

    def residual_backward(self, cells: Tensor, rgb: Tensor, residual: Tensor, reference: Tensor | None, height: int,
                          width: int, factors: tuple[int, ...], g_res: float, g_flow: float,
                          d_coarse: list[Tensor]) -> Tensor:
        """``(C, P)`` gradient of ``rgb`` from the sums' gradients and the coarse levels' (contiguous)."""
        d_rgb = torch.empty_like(rgb)
        tables = _level_tables(factors, d_coarse)
        _check(self._residual_backward(cells.shape[0], rgb.shape[0], height, width, len(factors),
                                       *(ptr(t) for t in tables), ptr(cells), ptr(rgb), ptr(residual),
                                       None if reference is None else ptr(reference), g_res, g_flow, ptr(d_rgb)))
        return d_rgb


def _check(ok: int) -> None:
    """The kernels' status: 0 when a cell lay outside the video (nothing was touched from there on)."""
    if not ok:
        raise IndexError("a cell lies outside the video (or the box walk's row tables could not be allocated)")


def _level_tables(factors: tuple[int, ...], levels: list[Tensor]) -> tuple[Tensor, Tensor, Tensor]:
    """int64 ``(L,)`` factors, row strides and data addresses of the ``(C, n·h·w)`` coarse levels."""
    return (torch.tensor(factors, dtype=torch.int64), torch.tensor([t.shape[1] for t in levels], dtype=torch.int64),
            torch.tensor([t.data_ptr() for t in levels], dtype=torch.int64))


def box_kernel(dtype: torch.dtype, device: torch.device) -> BoxKernel | None:
    """The kernel for ``dtype`` on ``device``, or ``None`` where it cannot run."""
    return bound("box_average", dtype, device, BoxKernel)
