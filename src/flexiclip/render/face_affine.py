"""Each deformed face's affine map back to its rest triangle: the renderer's texture lookup maps."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import Tensor
from torch.autograd.function import FunctionCtx

from flexiclip.native.binding import check_backend, native_missing
from flexiclip.native.face_affine import AffineKernel, affine_kernel

__all__ = ["MIN_DET", "face_affine"]

#: Smallest |determinant| (canvas pixels²) of a deformed face's edge matrix; below it the
#: face is treated as collapsed (it covers almost no samples) and uses this, so that its
#: inverse map (and gradient) stays finite.
MIN_DET = 1e-10


class _FaceAffine(torch.autograd.Function):
    """The C kernel's maps (``face_affine.c``), differentiable in the corners."""

    @staticmethod
    def forward(ctx: FunctionCtx, corners: Tensor, rest_edges: Tensor, rest_origin: Tensor,
                kernel: AffineKernel) -> Tensor:
        ctx.save_for_backward(corners, rest_edges)
        ctx.kernel = kernel  # type: ignore[attr-defined]
        return kernel.forward(corners, rest_edges, rest_origin, MIN_DET)

    @staticmethod
    def backward(ctx: Any, d_maps: Tensor) -> tuple[Tensor | None, None, None, None]:
        corners, rest_edges = ctx.saved_tensors
        return ctx.kernel.backward(corners, rest_edges, MIN_DET, d_maps.contiguous()), None, None, None


def face_affine(corners: Tensor, rest_edges: Tensor, rest_origin: Tensor, backend: str = "auto") -> Tensor:
    """``(6, n·F)`` maps deformed canvas → rest canvas of every face of every frame.

    With ``D = [b − a, c − a]`` the deformed edges of a face (corners ``a, b, c``) and ``R`` its
    rest edges, the map is ``x ↦ M x + t`` with ``M = R D⁻¹`` and ``t = a_rest − M a``, written as
    the rows ``(M00, M01, t0, M10, M11, t1)``; frame-major columns (``frame · F + face``). A
    collapsed face (``|det D| < MIN_DET``) uses ``det D = MIN_DET``.

    Parameters
    ----------
    corners : Tensor
        ``(n, F, 3, 2)`` deformed corners, differentiable.
    rest_edges : Tensor
        ``(F, 2, 2)`` rest edges as columns (constants).
    rest_origin : Tensor
        ``(F, 2)`` rest corner ``a`` of each face (constants).
    backend : str
        ``auto`` (default): one C pass over the faces each way
        (:mod:`flexiclip.native.face_affine`) where it runs, else torch; ``native`` (or
        ``RuntimeError``); ``torch``. The same values and gradients to rounding.

    Returns
    -------
    Tensor
        ``(6, n·F)`` in the dtype of ``corners``.
    """
    check_backend(backend)
    edges, origin = rest_edges.to(corners.dtype), rest_origin.to(corners.dtype)
    kernel = None if backend == "torch" or edges.requires_grad or origin.requires_grad else (
        affine_kernel(corners.dtype, corners.device))
    if kernel is not None and corners.ndim == 4 and corners.shape[2:] == (3, 2):
        apply: Callable[..., Tensor] = _FaceAffine.apply
        return apply(corners.contiguous(), edges.contiguous(), origin.contiguous(), kernel)
    native_missing(backend, "face-map kernel", f"{corners.dtype} on {corners.device}")
    a, b, c = corners.unbind(2)
    e1, e2 = b - a, c - a
    det = e1[..., 0] * e2[..., 1] - e2[..., 0] * e1[..., 1]
    # Collapsed faces cover (almost) no samples; keep their inverse finite.
    det = torch.where(det.abs() < MIN_DET, torch.full_like(det, MIN_DET), det)
    inv = torch.stack(
        [torch.stack([e2[..., 1], -e2[..., 0]], -1), torch.stack([-e1[..., 1], e1[..., 0]], -1)], -2
    ) / det[..., None, None]  # rows of D^-1, D = [e1 e2]
    M = edges @ inv  # (n, F, 2, 2)
    t = origin - (M @ a[..., None])[..., 0]
    return torch.stack([M[..., 0, 0], M[..., 0, 1], t[..., 0], M[..., 1, 0], M[..., 1, 1], t[..., 1]]).flatten(1)
