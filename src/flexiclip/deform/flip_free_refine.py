"""Unfold the flipped triangles of posed meshes, keeping their constrained vertices.

The Poisson posing (``g(J, K, p)`` with rotation-aware local/global iterations)
finds a least-squares mesh for given Jacobians; when a limb turns far about a
junction (a shoulder sweeping past the neck at 110°) the faces at the pivot are
squeezed and some fold over, whatever the start or iteration count. A
flip-free mesh through the same keypoints usually exists: this finds one per
frame that has a flipped face, by minimising over the free vertices

    E(V) = Σ_f a_f ( ‖∇V_f − T_f‖² + w · max(0, δ − det ∇V_f)² )

with the constrained vertices held where they are. ``T_f`` is the frame's own
Jacobian where it is not flipped, and its nearest rotation where it is, so the
mesh moves only as much as unfolding needs; the second term is a one-sided
barrier on the area ratio ``det ∇V_f`` (``> 0`` means the face keeps its
rest orientation). Frames without a flipped face are returned unchanged.
"""

from __future__ import annotations

import torch
from torch import Tensor

from flexiclip.mesh.jacobians import jacobians, rest_edge_inverse
from flexiclip.mesh.nearest_rotation import nearest_rotation

__all__ = ["flip_free_refine"]


def flip_free_refine(
    vertices: Tensor,
    rest_vertices: Tensor,
    faces: Tensor,
    fixed: Tensor,
    min_det: float = 0.2,
    barrier_weight: float = 1.0e3,
    max_iter: int = 300,
    rounds: int = 8,
) -> Tensor:
    """Posed meshes with their flipped faces unfolded.

    Parameters
    ----------
    vertices : Tensor
        ``(N, V, 2)`` posed vertices.
    rest_vertices : Tensor
        ``(V, 2)`` rest vertices (orientation reference).
    faces : Tensor
        ``(F, 3)`` int64 faces.
    fixed : Tensor
        ``(C,)`` int64 vertices that keep their posed position (the keypoint handles).
    min_det : float
        ``δ``: area ratios below it are penalised.
    barrier_weight : float
        ``w``, the weight of the barrier against the Jacobian term.
    max_iter, rounds : int
        L-BFGS iterations per round, and the most rounds: after a round that
        leaves a face folded, ``w`` grows tenfold; no fold left ends the refinement.

    Returns
    -------
    Tensor
        ``(N, V, 2)`` detached, same dtype and device: frames with a flipped face
        refined, the others (and every fixed vertex) exactly as given.
    """
    with torch.no_grad():
        v64 = vertices.detach().to(torch.float64)
        inverse = rest_edge_inverse(rest_vertices.detach().to(torch.float64), faces)
        jac = jacobians(v64, inverse, faces)  # (N, F, 2, 2)
        flipped = torch.linalg.det(jac) <= 0
        frames = torch.nonzero(flipped.any(dim=1)).flatten()
    if frames.numel() == 0:
        return vertices.detach().clone()
    ax, ay = rest_vertices[faces[:, 1]] - rest_vertices[faces[:, 0]], rest_vertices[faces[:, 2]] - rest_vertices[faces[:, 0]]
    area = 0.5 * (ax[:, 0] * ay[:, 1] - ax[:, 1] * ay[:, 0]).abs().to(torch.float64)
    area = area / area.sum()
    sub_jac, sub_flip = jac[frames], flipped[frames]
    target = torch.where(sub_flip[..., None, None], nearest_rotation(sub_jac), sub_jac)
    free_mask = torch.ones(v64.shape[1], dtype=torch.bool, device=v64.device)
    free_mask[fixed] = False
    free = torch.nonzero(free_mask).flatten()
    base = v64[frames]
    x = base[:, free].clone().requires_grad_(True)

    weight = float(barrier_weight)

    def determinants() -> Tensor:
        j = jacobians(base.index_copy(1, free, x), inverse, faces)
        return j, j[..., 0, 0] * j[..., 1, 1] - j[..., 0, 1] * j[..., 1, 0]

    def energy() -> Tensor:
        j, det = determinants()
        fit = ((j - target) ** 2).sum((-1, -2))
        return (area * (fit + weight * torch.relu(min_det - det) ** 2)).sum()

    opt = torch.optim.LBFGS([x], max_iter=max_iter, line_search_fn="strong_wolfe", tolerance_grad=1e-12)

    def closure() -> Tensor:
        opt.zero_grad()
        e = energy()
        e.backward()
        return e

    with torch.enable_grad():
        for _ in range(rounds):
            opt.step(closure)
            with torch.no_grad():
                if not (determinants()[1] <= 0).any():
                    break
            weight *= 10.0  # faces still folded: stiffen the barrier
    out = v64.clone()
    out[frames] = base.index_copy(1, free, x.detach())
    return out.to(vertices.dtype)
