"""ctypes binding of ``lu_solve.c``: many right-hand sides through a sparse LU factor at once.

:func:`lu_solve_kernel` returns an :class:`LUSolve` on the CPU (a C compiler on ``PATH``),
else ``None``; :class:`LUFactors` holds a factor ``Pr A Pc = L U`` in the kernel's layout,
made by :func:`lu_factors` from scipy's ``splu``.
:mod:`flexiclip.deform.sparse_cholesky` uses them as its ``native`` backend.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import torch
from torch import Tensor

from flexiclip.native.binding import ADDRESS, I64, bound, c_function, ptr

__all__ = ["LUFactors", "LUSolve", "lu_factors", "lu_solve_kernel"]


@dataclass(frozen=True)
class LUFactors:
    """``Pr A Pc = L U`` in CSR, as ``lu_solve.c`` reads it (int32 indices, float64 values).

    Attributes
    ----------
    perm_r, perm_c : Tensor
        ``(n,)`` the row and column permutations (scipy's ``perm_r``, ``perm_c``).
    lower : tuple of Tensor
        ``indptr (n + 1,)``, ``indices``, ``data`` of ``L``'s strict lower part (unit diagonal).
    upper : tuple of Tensor
        The same of ``U``'s strict upper part.
    diagonal_inverse : Tensor
        ``(n,)`` ``1 / diag(U)``.
    """

    perm_r: Tensor
    perm_c: Tensor
    lower: tuple[Tensor, Tensor, Tensor]
    upper: tuple[Tensor, Tensor, Tensor]
    diagonal_inverse: Tensor

    @property
    def size(self) -> int:
        return int(self.perm_r.shape[0])


def _csr_parts(matrix: sp.csr_matrix) -> tuple[Tensor, Tensor, Tensor]:
    matrix.sort_indices()
    return (torch.from_numpy(matrix.indptr.astype(np.int32)), torch.from_numpy(matrix.indices.astype(np.int32)),
            torch.from_numpy(matrix.data.astype(np.float64)))


def lu_factors(lu: Any) -> LUFactors:
    """The kernel's :class:`LUFactors` of a ``scipy.sparse.linalg.splu`` result (an ``SuperLU``)."""
    lower = sp.tril(sp.csr_matrix(lu.L), -1, format="csr")
    u = sp.csr_matrix(lu.U)
    upper = sp.triu(u, 1, format="csr")
    return LUFactors(torch.from_numpy(lu.perm_r.astype(np.int32)), torch.from_numpy(lu.perm_c.astype(np.int32)),
                     _csr_parts(lower), _csr_parts(upper), torch.from_numpy(1.0 / u.diagonal()))


class LUSolve:
    """``lu_solve`` (float64)."""

    def __init__(self, lib: ctypes.CDLL, _real: object = None) -> None:
        self._solve = c_function(lib, "lu_solve", [I64] * 2 + [ADDRESS] * 12)

    def solve(self, factors: LUFactors, rhs: Tensor) -> Tensor:
        """``A⁻¹ rhs`` for ``(n, K)`` float64 ``rhs`` on the CPU: ``(n, K)``, contiguous."""
        b = rhs.contiguous()  # (held here through the call)
        n, k = b.shape
        x, scratch = torch.empty_like(b), torch.empty_like(b)
        self._solve(n, k, ptr(factors.perm_r), ptr(factors.perm_c), *(ptr(t) for t in factors.lower),
                    *(ptr(t) for t in factors.upper), ptr(factors.diagonal_inverse), ptr(b), ptr(scratch), ptr(x))
        return x


def lu_solve_kernel() -> LUSolve | None:
    """The kernel (float64, on the CPU), or ``None`` where it cannot run."""
    return bound("lu_solve", torch.float64, torch.device("cpu"), LUSolve)
