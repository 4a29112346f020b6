"""Per-face Jacobians ``∂x_deformed / ∂x_rest`` of a deformed 2-D mesh (torch)."""

from __future__ import annotations

import torch

from flexiclip.errors import MeshError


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


def jacobians(
    vertices: torch.Tensor, rest_inverse: torch.Tensor, faces: torch.Tensor
) -> torch.Tensor:
    """Jacobian of the piecewise-affine map rest → deformed on every face.

    ``J[f] = D[f] @ E⁻¹[f]`` with ``D = [q1 - q0, q2 - q0]`` the deformed edges, so
    ``J[f, k, a] = ∂x_k / ∂X_a`` (rows are output coordinates) and an affine map
    ``x ↦ A x + b`` gives ``J = A`` on every face. Differentiable in ``vertices``.

    Parameters
    ----------
    vertices : torch.Tensor
        ``(..., V, 2)`` deformed positions (any batch shape).
    rest_inverse : torch.Tensor
        ``(F, 2, 2)`` from :func:`rest_edge_inverse`.
    faces : torch.Tensor
        ``(F, 3)`` integer vertex indices.

    Returns
    -------
    torch.Tensor
        ``(..., F, 2, 2)`` in the dtype and device of ``vertices``.
    """
    faces = faces.to(device=vertices.device, dtype=torch.long)
    edges = _edge_matrix(vertices, faces)
    return edges @ rest_inverse.to(device=vertices.device, dtype=vertices.dtype)
