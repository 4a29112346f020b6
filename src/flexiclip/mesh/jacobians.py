"""Per-face Jacobians ``∂x_deformed / ∂x_rest`` of a deformed 2-D mesh (torch)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch.autograd.function import FunctionCtx

from flexiclip.errors import MeshError
from flexiclip.native.binding import check_backend, native_missing
from flexiclip.native.face_jacobians import JacobiansKernel, jacobians_kernel


def _edge_matrix(vertices: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """Edge matrices ``[p1 - p0, p2 - p0]`` (edges as columns), ``(..., F, 2, 2)``."""
    # index_select (backward: index_add) is faster on the CPU than advanced indexing
    p0 = vertices.index_select(-2, faces[:, 0])
    p1 = vertices.index_select(-2, faces[:, 1])
    p2 = vertices.index_select(-2, faces[:, 2])
    return torch.stack([p1 - p0, p2 - p0], dim=-1)


def rest_edge_inverse(rest_vertices: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """Inverse rest edge matrices, the constant part of :func:`jacobians`.

    Parameters
    ----------
    rest_vertices : torch.Tensor
        ``(V, 2)`` rest positions.
    faces : torch.Tensor
        ``(F, 3)`` integer vertex indices.

    Returns
    -------
    torch.Tensor
        ``(F, 2, 2)`` ``E⁻¹`` with ``E = [p1 - p0, p2 - p0]``; dtype and device of
        ``rest_vertices``.

    Raises
    ------
    MeshError
        If a face is degenerate.
    """
    faces = faces.to(device=rest_vertices.device, dtype=torch.long)
    edges = _edge_matrix(rest_vertices, faces)
    det = edges[..., 0, 0] * edges[..., 1, 1] - edges[..., 0, 1] * edges[..., 1, 0]
    scale = (rest_vertices.amax(0) - rest_vertices.amin(0)).max() if rest_vertices.numel() else 0
    if faces.shape[0] and bool((det.abs() <= 1e-12 * float(scale) ** 2).any()):
        raise MeshError("mesh has a degenerate (zero-area) face; re-mesh with a quality constraint")
    inverse: torch.Tensor = torch.linalg.inv(edges)
    return inverse


class _Jacobians(torch.autograd.Function):
    """The C kernel's Jacobians of ``(B, V, 2)`` vertices; backward: its scatter into the vertices."""

    @staticmethod
    def forward(ctx: FunctionCtx, vertices: torch.Tensor, faces: torch.Tensor, inverse: torch.Tensor,
                kernel: JacobiansKernel) -> torch.Tensor:
        ctx.save_for_backward(faces, inverse)
        ctx.kernel, ctx.num_vertices = kernel, vertices.shape[1]  # type: ignore[attr-defined]
        return kernel.forward(vertices.contiguous(), faces, inverse)

    @staticmethod
    def backward(ctx: Any, d_jac: torch.Tensor) -> tuple[torch.Tensor | None, ...]:
        faces, inverse = ctx.saved_tensors
        return ctx.kernel.backward(d_jac.contiguous(), faces, inverse, ctx.num_vertices), None, None, None


def jacobians(
    vertices: torch.Tensor, rest_inverse: torch.Tensor, faces: torch.Tensor, backend: str = "auto"
) -> torch.Tensor:
    """Jacobian of the piecewise-affine map rest → deformed on every face.

    ``J[f] = D[f] @ E⁻¹[f]`` with ``D = [q1 - q0, q2 - q0]`` the deformed edges, so
    ``J[f, k, a] = ∂x_k / ∂X_a`` (rows are output coordinates) and an affine map
    ``x ↦ A x + b`` gives ``J = A`` on every face. Differentiable in ``vertices``
    (and in ``rest_inverse``, where it requires a gradient: the torch code then runs).

    Parameters
    ----------
    vertices : torch.Tensor
        ``(..., V, 2)`` deformed positions (any batch shape).
    rest_inverse : torch.Tensor
        ``(F, 2, 2)`` from :func:`rest_edge_inverse`.
    faces : torch.Tensor
        ``(F, 3)`` integer vertex indices.
    backend : str
        ``auto`` (default): one C pass over the faces (:mod:`flexiclip.native.face_jacobians`)
        where it runs, else torch (gathers and a batched product); ``native`` (or
        ``RuntimeError``); ``torch``. The same values and gradients to rounding.

    Returns
    -------
    torch.Tensor
        ``(..., F, 2, 2)`` in the dtype and device of ``vertices``.
    """
    check_backend(backend)
    faces = faces.to(device=vertices.device, dtype=torch.long)
    inverse = rest_inverse.to(device=vertices.device, dtype=vertices.dtype)
    kernel = None if backend == "torch" or inverse.requires_grad else jacobians_kernel(vertices.dtype, vertices.device)
    num_vertices = vertices.shape[-2] if vertices.ndim >= 2 else 0
    in_range = faces.numel() == 0 or (num_vertices > 0 and int(faces.min()) >= 0 and int(faces.max()) < num_vertices)
    if kernel is None or vertices.ndim < 2 or vertices.shape[-1] != 2 or not in_range:
        native_missing(backend, "Jacobian kernel", f"{vertices.dtype} on {vertices.device}")
        edges = _edge_matrix(vertices, faces)  # (out-of-range faces raise here, as index_select does)
        return edges @ inverse
    batch = vertices.shape[:-2]
    apply: Callable[..., torch.Tensor] = _Jacobians.apply
    jac = apply(vertices.reshape(-1, num_vertices, 2), faces.contiguous(), inverse.contiguous(), kernel)
    return jac.view(*batch, faces.shape[0], 2, 2)
