"""ctypes binding of ``face_jacobians.c``: a mesh's per-face Jacobians, and their backward.

:func:`jacobians_kernel` returns a :class:`JacobiansKernel` for float32 or float64 on the CPU
(a C compiler on ``PATH``), else ``None``; :mod:`flexiclip.mesh.jacobians` wraps it in an
autograd function.
"""

from __future__ import annotations

import ctypes

import torch
from torch import Tensor

from flexiclip.native.binding import ADDRESS, I64, bound, c_function, ptr

__all__ = ["JacobiansKernel", "jacobians_kernel"]


class JacobiansKernel:
    """``jacobians_forward`` and ``jacobians_backward`` of one precision."""

    def __init__(self, lib: ctypes.CDLL, _real: object = None) -> None:
        self._forward, self._backward = (c_function(lib, name, [I64] * 3 + [ADDRESS] * 4)
                                         for name in ("jacobians_forward", "jacobians_backward"))

    def forward(self, vertices: Tensor, faces: Tensor, inverse: Tensor) -> Tensor:
        """``(B, F, 2, 2)`` Jacobians of ``vertices (B, V, 2)`` (all contiguous, ``faces`` int64)."""
        batch, num_vertices = vertices.shape[:2]
        jac = vertices.new_empty(batch, faces.shape[0], 2, 2)
        self._forward(batch, num_vertices, faces.shape[0], ptr(vertices), ptr(faces), ptr(inverse), ptr(jac))
        return jac

    def backward(self, d_jac: Tensor, faces: Tensor, inverse: Tensor, num_vertices: int) -> Tensor:
        """``(B, V, 2)`` gradient of the vertices from ``d_jac (B, F, 2, 2)`` (contiguous)."""
        d_x = d_jac.new_zeros(d_jac.shape[0], num_vertices, 2)
        self._backward(d_jac.shape[0], num_vertices, faces.shape[0], ptr(faces), ptr(inverse), ptr(d_jac), ptr(d_x))
        return d_x


def jacobians_kernel(dtype: torch.dtype, device: torch.device) -> JacobiansKernel | None:
    """The kernel for ``dtype`` on ``device``, or ``None`` where it cannot run."""
    return bound("face_jacobians", dtype, device, JacobiansKernel)
