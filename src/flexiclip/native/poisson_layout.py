"""ctypes binding of ``poisson_layout.c``: Jacobians to the Poisson solver's float64 columns, and back.

:func:`poisson_layout_kernel` returns a :class:`PoissonLayout` for float32 or float64
Jacobians on the CPU (a C compiler on ``PATH``), else ``None``;
:mod:`flexiclip.deform.poisson_solver` falls back to torch's strided copies.
"""

from __future__ import annotations

import ctypes

import torch
from torch import Tensor

from flexiclip.native.binding import ADDRESS, I64, bound, c_function, ptr

__all__ = ["PoissonLayout", "poisson_layout_kernel"]


class PoissonLayout:
    """``jacobians_to_columns`` and ``columns_to_jacobians`` of one precision."""

    def __init__(self, lib: ctypes.CDLL, _real: object = None) -> None:
        self._to_columns = c_function(lib, "jacobians_to_columns", [I64] * 2 + [ADDRESS] * 2)
        self._to_jacobians = c_function(lib, "columns_to_jacobians", [I64] * 2 + [ADDRESS] * 2)

    def to_columns(self, jac: Tensor) -> Tensor:
        """``(2F, 2N)`` float64 columns (row ``2f + a``, column ``2n + k``: ``jac[n, f, k, a]``) of ``(N, F, 2, 2)``."""
        n, f = jac.shape[:2]
        jac = jac.contiguous()  # (held here through the call)
        cols = torch.empty((2 * f, 2 * n), dtype=torch.float64)
        self._to_columns(n, f, ptr(jac), ptr(cols))
        return cols

    def to_jacobians(self, cols: Tensor, dtype: torch.dtype) -> Tensor:
        """The ``(N, F, 2, 2)`` Jacobians of ``dtype`` (the kernel's) of ``(2F, 2N)`` float64 columns."""
        f, n = cols.shape[0] // 2, cols.shape[1] // 2
        cols = cols.contiguous()  # (held here through the call)
        jac = torch.empty((n, f, 2, 2), dtype=dtype)
        self._to_jacobians(n, f, ptr(cols), ptr(jac))
        return jac


def poisson_layout_kernel(dtype: torch.dtype, device: torch.device) -> PoissonLayout | None:
    """The kernel for Jacobians of ``dtype`` on ``device``, or ``None`` where it cannot run."""
    return bound("poisson_layout", dtype, device, PoissonLayout)
