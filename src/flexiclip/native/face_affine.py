"""ctypes binding of ``face_affine.c``: each deformed face's affine map to its rest triangle, and back.

:func:`affine_kernel` returns an :class:`AffineKernel` for float32 or float64 on the CPU (a C
compiler on ``PATH``), else ``None``; :mod:`flexiclip.render.face_affine` wraps it in an autograd
function.
"""

from __future__ import annotations

import ctypes

import torch
from torch import Tensor

from flexiclip.native.binding import ADDRESS, I64, bound, c_function, ptr

__all__ = ["AffineKernel", "affine_kernel"]

#: The torch code's roundings: no fused multiply-adds.
_FLAGS = ("-ffp-contract=off",)


class AffineKernel:
    """``affine_forward`` and ``affine_backward`` of one precision."""

    def __init__(self, lib: ctypes.CDLL, real: type[ctypes.c_float] | type[ctypes.c_double]) -> None:
        self._forward = c_function(lib, "affine_forward", [I64, I64, real] + [ADDRESS] * 4)
        self._backward = c_function(lib, "affine_backward", [I64, I64, real] + [ADDRESS] * 4)

    def forward(self, corners: Tensor, rest_edges: Tensor, rest_origin: Tensor, min_det: float) -> Tensor:
        """``(6, n·F)`` maps of ``corners (n, F, 3, 2)`` (all contiguous, one dtype)."""
        n, faces = corners.shape[:2]
        maps = corners.new_empty(6, n * faces)
        self._forward(n, faces, min_det, ptr(corners), ptr(rest_edges), ptr(rest_origin), ptr(maps))
        return maps

    def backward(self, corners: Tensor, rest_edges: Tensor, min_det: float, d_maps: Tensor) -> Tensor:
        """``(n, F, 3, 2)`` gradient of the corners from ``d_maps (6, n·F)`` (contiguous)."""
        n, faces = corners.shape[:2]
        d_corners = torch.empty_like(corners)
        self._backward(n, faces, min_det, ptr(corners), ptr(rest_edges), ptr(d_maps), ptr(d_corners))
        return d_corners


def affine_kernel(dtype: torch.dtype, device: torch.device) -> AffineKernel | None:
    """The kernel for ``dtype`` on ``device``, or ``None`` where it cannot run."""
    return bound("face_affine", dtype, device, AffineKernel, _FLAGS)
