"""Factor a sparse symmetric positive-definite matrix once, solve many times.

Three backends:

- ``"native"``: SuperLU's factor (scipy's ``splu`` in symmetric mode, as ``"scipy"``)
  solved by a C kernel (:mod:`flexiclip.native.lu_solve`) that sweeps all right-hand
  sides at once, row by row. On the Poisson solver's ``(1024, 48)`` systems it is 3x
  faster than cholespy and 8x faster than SuperLU's own solve (one thread). CPU only:
  a CUDA right-hand side is solved by cholespy on the GPU where it imports, else on the
  CPU and sent back.
- ``"cholespy"``: :class:`cholespy.CholeskySolverD` (CHOLMOD analysis and factor;
  solves on the CPU or, from CUDA tensors, on the GPU). A solver is built lazily
  per device the first time a right-hand side from that device arrives.
- ``"scipy"``: :func:`scipy.sparse.linalg.splu` in symmetric mode (LU without
  pivoting, which is stable for SPD matrices; CPU only, CUDA right-hand sides
  travel to the CPU and back). Several times slower than cholespy on many columns.

``"auto"`` uses ``"native"`` where its kernel runs (a C compiler), else cholespy when it
imports, else scipy. Everything is
float64: the systems built here (``LᵀL + λ KᵀK``) have squared condition numbers.
"""

from __future__ import annotations

import atexit
import weakref

import logging
from typing import Any
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import torch
from torch.autograd.function import FunctionCtx, once_differentiable

from flexiclip.errors import MeshError
from flexiclip.native.lu_solve import LUFactors, LUSolve, lu_factors, lu_solve_kernel

logger = logging.getLogger(__name__)

BACKENDS = ("auto", "native", "cholespy", "scipy")
_CUDA_MAX_RHS = 128  # cholespy's CUDA solve takes at most 128 columns at a time


def _cholespy_available() -> bool:
    try:
        import cholespy  # noqa: F401
    except ImportError:
        return False
    return True


#: Factorisations alive now. cholespy's nanobind objects still alive at interpreter
#: shutdown make nanobind print "leaked instance" warnings; freeing them at exit avoids it.
_LIVE: weakref.WeakSet[SparseCholesky] = weakref.WeakSet()


@atexit.register
def _free_factors_at_exit() -> None:
    for factor in list(_LIVE):
        factor._solvers.clear()


class SparseCholesky:
    """Prefactored symmetric positive-definite sparse matrix ``S``.

    Parameters
    ----------
    matrix : scipy.sparse.spmatrix
        ``(n, n)`` symmetric positive-definite matrix (full storage, both triangles).
    backend : str
        ``"auto"`` (native where its kernel runs, else cholespy if available, else scipy),
        ``"native"``, ``"cholespy"`` or ``"scipy"``.

    Raises
    ------
    MeshError
        If the matrix is not positive definite.
    ValueError
        If the backend name is unknown or the matrix is not square.
    """

    def __init__(self, matrix: sp.spmatrix, backend: str = "auto") -> None:
        if backend not in BACKENDS:
            raise ValueError(f"unknown sparse Cholesky backend {backend!r}; use one of {BACKENDS}")
        if backend == "auto":
            backend = ("native" if lu_solve_kernel() is not None else
                       "cholespy" if _cholespy_available() else "scipy")
        elif backend == "native" and lu_solve_kernel() is None:
            raise RuntimeError("the C LU-solve kernel cannot run here (no C compiler)")
        csr = sp.csr_matrix(matrix, dtype=np.float64)
        if csr.shape[0] != csr.shape[1]:
            raise ValueError(f"matrix must be square, got shape {csr.shape}")
        csr.sum_duplicates()
        csr.sort_indices()
        self.backend: str = backend
        self.size: int = int(csr.shape[0])
        self._csr = csr
        self._solvers: dict[str, Any] = {}
        self._lu: LUFactors | None = None  # the native backend's factor
        _LIVE.add(self)
        self._solver_for(torch.device("cpu"))  # factor now: fail early, time it here

    def _solver_for(self, device: torch.device) -> Any:
        key = str(device)
        if key in self._solvers:
            return self._solvers[key]
        solver: Any
        if self.backend == "native" and device.type != "cpu" and not _cholespy_available():
            return self._solver_for(torch.device("cpu"))  # solved on the CPU and sent back
        if self.backend == "native" and device.type == "cpu":
            self._lu = lu_factors(self._superlu())
            if not bool((self._lu.diagonal_inverse > 0).all()):  # a pivot <= 0: not SPD
                raise MeshError("deformation system is not positive definite (a pivot of its factor is <= 0)")
            solver = lu_solve_kernel()
        elif self.backend == "scipy":
            if self._solvers:
                return next(iter(self._solvers.values()))
            solver = self._superlu()
        else:  # cholespy (and native's CUDA solves)
            import cholespy

            indptr = torch.from_numpy(self._csr.indptr.astype(np.int32)).to(device)
            indices = torch.from_numpy(self._csr.indices.astype(np.int32)).to(device)
            data = torch.from_numpy(self._csr.data).to(device)
            try:
                solver = cholespy.CholeskySolverD(
                    self.size, indptr, indices, data, cholespy.MatrixType.CSR
                )
            except ValueError as exc:  # "Matrix is not positive definite!"
                raise MeshError(f"deformation system is not positive definite ({exc})") from exc
        self._solvers[key] = solver
        return solver

    def _superlu(self) -> Any:
        """SuperLU's factor of the matrix (``splu``)."""
        try:
            # SPD: no pivoting, symmetric fill-reducing ordering (~4x faster than default)
            return spla.splu(self._csr.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                             options={"SymmetricMode": True})
        except RuntimeError as exc:  # "Factor is exactly singular"
            raise MeshError(f"deformation system is singular ({exc})") from exc

    def solve(self, rhs: torch.Tensor) -> torch.Tensor:
        """Solve ``S X = rhs`` for all columns at once.

        Parameters
        ----------
        rhs : torch.Tensor
            ``(n, K)`` or ``(n,)`` float64, any device.

        Returns
        -------
        torch.Tensor
            Same shape, dtype float64, on the device of ``rhs``.
        """
        if rhs.dtype != torch.float64:
            raise TypeError(f"SparseCholesky.solve needs float64, got {rhs.dtype}")
        if rhs.shape[0] != self.size:
            raise ValueError(f"rhs has {rhs.shape[0]} rows, matrix has {self.size}")
        vector = rhs.dim() == 1
        b = (rhs[:, None] if vector else rhs).detach()
        solver = self._solver_for(b.device)
        if isinstance(solver, LUSolve):  # native (and CUDA columns where cholespy is missing)
            assert self._lu is not None
            out = solver.solve(self._lu, b.cpu()).to(b.device)
        elif self.backend == "scipy":
            x_np = solver.solve(b.cpu().numpy())
            out = torch.from_numpy(np.ascontiguousarray(x_np)).to(b.device)
        else:
            step = _CUDA_MAX_RHS if b.is_cuda else max(b.shape[1], 1)
            chunks = []
            for start in range(0, b.shape[1], step):
                part = b[:, start : start + step].contiguous()
                res = torch.empty_like(part)
                solver.solve(part, res)
                chunks.append(res)
            out = torch.cat(chunks, dim=1) if len(chunks) != 1 else chunks[0]
        return out[:, 0] if vector else out


class SparseOperator:
    """A fixed sparse matrix applied to dense torch tensors on any device.

    On the CPU the product runs in scipy (faster than torch sparse there); on other
    devices through a float64 torch COO tensor built once per device.

    Parameters
    ----------
    matrix : scipy.sparse.spmatrix
        ``(r, c)`` matrix, stored as float64.
    """

    def __init__(self, matrix: sp.spmatrix) -> None:
        self._csr = sp.csr_matrix(matrix, dtype=np.float64)
        self._csr.sum_duplicates()
        self.shape: tuple[int, int] = (int(self._csr.shape[0]), int(self._csr.shape[1]))
        self._transpose: SparseOperator | None = None
        self._device_tensors: dict[str, torch.Tensor] = {}

    @property
    def T(self) -> SparseOperator:  # noqa: N802 - matrix notation
        """The transposed operator (built once)."""
        if self._transpose is None:
            self._transpose = SparseOperator(self._csr.T)
            self._transpose._transpose = self
        return self._transpose

    def __matmul__(self, dense: torch.Tensor) -> torch.Tensor:
        """``matrix @ dense`` for float64 ``dense`` ``(c, K)`` → ``(r, K)``, same device."""
        if dense.dtype != torch.float64:
            raise TypeError(f"SparseOperator needs float64, got {dense.dtype}")
        dense = dense.detach()
        if dense.device.type == "cpu":
            return torch.from_numpy(np.asarray(self._csr @ dense.numpy()))
        key = str(dense.device)
        if key not in self._device_tensors:
            coo = self._csr.tocoo()
            index = torch.from_numpy(np.stack([coo.row, coo.col]).astype(np.int64))
            self._device_tensors[key] = torch.sparse_coo_tensor(
                index, torch.from_numpy(coo.data), self.shape, check_invariants=False
            ).coalesce().to(dense.device)
        product: torch.Tensor = torch.sparse.mm(self._device_tensors[key], dense)
        return product


class _SymmetricSolve(torch.autograd.Function):
    """``X = S⁻¹ B`` for symmetric ``S``; the backward is one more solve."""

    @staticmethod
    def forward(ctx: FunctionCtx, rhs: torch.Tensor, factor: SparseCholesky) -> torch.Tensor:
        ctx.factor = factor  # type: ignore[attr-defined]
        return factor.solve(rhs)

    @staticmethod
    @once_differentiable
    def backward(ctx: FunctionCtx, grad: torch.Tensor) -> tuple[torch.Tensor, None]:
        return ctx.factor.solve(grad.contiguous()), None  # type: ignore[attr-defined]


def symmetric_solve(factor: SparseCholesky, rhs: torch.Tensor) -> torch.Tensor:
    """Differentiable ``S⁻¹ rhs`` (``(n, K)`` float64) with a prefactored symmetric ``S``."""
    solve: Callable[..., torch.Tensor] = _SymmetricSolve.apply
    return solve(rhs, factor)
