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

Only a neighbourhood of the folds moves: the free vertices within ``rings``
vertex rings of a flipped face (the energy of the faces beyond them is
constant). In the folds of a trained Pip run (8 frames, 1–2 flipped faces
each), the vertices beyond three rings moved less than 0.02 px in the
whole-mesh solve of the first release (L-BFGS, 300 iterations), and the local
solve here gives its mesh to 0.01 px at a tenth of the time. The minimiser is
Levenberg–Marquardt on the two residuals ``√a_f (∇V_f − T_f)`` and
``√(w a_f) max(0, δ − det ∇V_f)``, on float64 CPU copies, with dense per-frame
normal equations of the small region (``torch.optim``, which imports
``torch._dynamo``, about 1.5 s, is not needed then). Each round starts every frame
at damping ``λ = 1e-3``; a step solves ``(H + λ diag H + 1e-12) s = −g`` (``H``, ``g``
the Gauss–Newton system of the two residuals); a frame takes it if it lowers the
frame's energy (then ``λ /= 3``), else stays put (``λ ×= 10``); a frame stops once a
step it takes gains less than ``1e-7`` of its energy, or once ``λ > 1e10``, and the
round once every frame has stopped or after ``max_iter`` steps. Where the region is
large (many frames folded over a wide area, as after a 110° limb raise) or a fold
survives the local rounds, the first release's L-BFGS over every free vertex runs
instead (``max_iter`` iterations a round, strong Wolfe line search, gradient tolerance
1e-12, :data:`LBFGS_HISTORY` curvature pairs). Which of the two ran, on how many frames,
and why the fall-back, is logged at DEBUG level (logger ``flexiclip.deform.flip_free_refine``).
"""

from __future__ import annotations

import logging

import torch
from torch import Tensor

from flexiclip.mesh.jacobians import jacobians, rest_edge_inverse
from flexiclip.mesh.nearest_rotation import nearest_rotation

__all__ = ["flip_free_refine"]

log = logging.getLogger(__name__)

#: Levenberg–Marquardt stops on a frame once an accepted step lowers its energy by less than this (relative).
_TOLERANCE = 1e-7
#: Curvature pairs the whole-mesh L-BFGS keeps (torch's default is 100). Its two-loop recursion is
#: ``2 · history`` tiny tensor ops an iteration, most of the time of a round: at 20, the folds of
#: ``benchmarks.quality.unfold_flips`` unfold as at 100 (no flipped face left, the same keypoint
#: errors) in 0.4–0.5x the time, and a hopeless clip (every frame folded) gives up in 3.8 s, not 13.3 s.
LBFGS_HISTORY = 20
#: Largest ``frames × (2 · moving vertices)³`` solved by the dense Levenberg–Marquardt (its normal
#: equations' Cholesky cost); larger regions use L-BFGS over the whole mesh.
_DENSE_BUDGET = 2.0e8


def flip_free_refine(
    vertices: Tensor,
    rest_vertices: Tensor,
    faces: Tensor,
    fixed: Tensor,
    min_det: float = 0.2,
    barrier_weight: float = 1.0e3,
    max_iter: int = 300,
    rounds: int = 8,
    rings: int = 4,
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
        Levenberg–Marquardt iterations per round (300), and the most rounds (8): after a
        round that leaves a face folded, ``w`` grows tenfold; no fold left ends the refinement.
    rings : int
        Vertex rings around the flipped faces that may move in the local solve (4;
        ``0``: none, always the whole-mesh L-BFGS).

    Returns
    -------
    Tensor
        ``(N, V, 2)`` detached, same dtype and device: frames with a flipped face
        refined, the others (and every fixed vertex) exactly as given.
    """
    with torch.no_grad():
        v64 = vertices.detach().to("cpu", torch.float64)
        rest64 = rest_vertices.detach().to("cpu", torch.float64)
        faces = faces.detach().to("cpu", torch.int64)
        inverse = rest_edge_inverse(rest64, faces)
        jac = jacobians(v64, inverse, faces)  # (N, F, 2, 2)
        flipped = torch.linalg.det(jac) <= 0
        frames = torch.nonzero(flipped.any(dim=1)).flatten()
    if frames.numel() == 0:
        return vertices.detach().clone()
    ax, ay = rest64[faces[:, 1]] - rest64[faces[:, 0]], rest64[faces[:, 2]] - rest64[faces[:, 0]]
    area = 0.5 * (ax[:, 0] * ay[:, 1] - ax[:, 1] * ay[:, 0]).abs()
    area = area / area.sum()
    sub_flip = flipped[frames]
    target = torch.where(sub_flip[..., None, None], nearest_rotation(jac[frames]), jac[frames])
    free_mask = torch.ones(v64.shape[1], dtype=torch.bool)
    free_mask[fixed.detach().to("cpu", torch.int64)] = False
    base = v64[frames].clone()
    seeds = torch.zeros(v64.shape[1], dtype=torch.bool)
    seeds[faces[sub_flip.any(dim=0)].flatten()] = True
    movable = free_mask & _rings(seeds, faces, rings) if rings > 0 else free_mask
    moving = int(movable.sum())
    start = base.clone()
    small = rings > 0 and 0 < base.shape[0] * (2 * moving) ** 3 <= _DENSE_BUDGET  # rings 0: always L-BFGS
    if small and _refine(base, movable, faces, inverse, target, area, min_det, barrier_weight, max_iter, rounds):
        log.debug("flip_free_refine: %d frames unfolded by the local solve (%d moving vertices)",
                  frames.numel(), moving)
    else:
        base = start  # a large or stubborn fold: L-BFGS over every free vertex, as the first release
        _refine_lbfgs(base, free_mask, faces, inverse, target, area, min_det, barrier_weight, max_iter, rounds)
        log.debug("flip_free_refine: %d frames refined by the whole-mesh L-BFGS (%s)", frames.numel(),
                  "the local solve left a fold" if small else
                  f"{moving} moving vertices: too many for the local solve" if rings > 0 else "rings=0")
    out = v64.clone()
    out[frames] = base
    return out.to(device=vertices.device, dtype=vertices.dtype)


def _rings(seeds: Tensor, faces: Tensor, rings: int) -> Tensor:
    """``(V,)`` bool: vertices within ``rings`` edge steps of a ``seeds`` vertex."""
    region = seeds.clone()
    for _ in range(rings):
        region[faces[region[faces].any(dim=1)].flatten()] = True
    return region


def _refine(base: Tensor, movable: Tensor, faces: Tensor, inverse: Tensor, target: Tensor, area: Tensor,
            min_det: float, barrier_weight: float, max_iter: int, rounds: int) -> bool:
    """Minimise the energy over the ``movable`` vertices of ``base`` (in place); True if no fold is left.

    Levenberg–Marquardt on the residuals ``√a_f (∇V_f − T_f)`` and ``√(w a_f) max(0, δ − det ∇V_f)``
    with dense per-frame normal equations (the moving region is small).
    """
    free = torch.nonzero(movable).flatten()
    near = torch.nonzero(movable[faces].any(dim=1)).flatten()  # faces whose energy can change
    if free.numel() == 0 or near.numel() == 0:
        return False
    n, m = base.shape[0], free.numel()
    f_near, inv_near, t_near, a_near = faces[near], inverse[near], target[:, near], area[near]
    # ∇V_f[r, c] = Σ_k coef[f, k, c] · V[corner k, r]: linear in the free coordinates
    coef = torch.cat([-(inv_near[:, :1] + inv_near[:, 1:]), inv_near], dim=1)  # (Fn, 3, 2)
    slot = torch.full((base.shape[1],), -1, dtype=torch.int64)
    slot[free] = torch.arange(m)
    local = slot[f_near]  # (Fn, 3), -1 for a held corner
    grad_op = torch.zeros(near.numel(), 2, m, dtype=base.dtype)  # (Fn, c, free vertex)
    for k in range(3):
        rows = torch.nonzero(local[:, k] >= 0).flatten()
        grad_op[rows, :, local[rows, k]] += coef[rows, k]
    sqrt_a = a_near.sqrt()
    fit_op = sqrt_a[:, None, None] * grad_op  # residual rows per (f, c), one coordinate at a time
    fit_hessian = torch.einsum("fcu,fcv->uv", fit_op, fit_op)  # same for x and y

    def jac_of(x: Tensor) -> Tensor:
        return jacobians(base.index_copy(1, free, x), inv_near, f_near)  # (n, Fn, 2, 2)

    def energy(j: Tensor, weight: float) -> Tensor:
        det = j[..., 0, 0] * j[..., 1, 1] - j[..., 0, 1] * j[..., 1, 0]
        return (a_near * (((j - t_near) ** 2).sum((-1, -2)) + weight * torch.relu(min_det - det) ** 2)).sum(-1)

    eye2 = torch.eye(2, dtype=base.dtype)
    hess_fit = torch.kron(fit_hessian, eye2)  # unknowns ordered (vertex, coordinate)
    x = base[:, free].clone()
    weight = float(barrier_weight)
    unfolded = False
    for _ in range(rounds):
        damping = torch.full((n,), 1e-3, dtype=base.dtype)
        done = torch.zeros(n, dtype=torch.bool)
        j = jac_of(x)
        e = energy(j, weight)
        for _ in range(max_iter):
            det = j[..., 0, 0] * j[..., 1, 1] - j[..., 0, 1] * j[..., 1, 0]
            active = (min_det - det).clamp_min(0.0)  # (n, Fn)
            # d det / d V[u, r] = Σ_c cof[f, r, c] · grad_op[f, c, u]
            cof = torch.stack([torch.stack([j[..., 1, 1], -j[..., 1, 0]], -1),
                               torch.stack([-j[..., 0, 1], j[..., 0, 0]], -1)], -2)  # (n, Fn, r, c)
            ddet = torch.einsum("nfrc,fcu->nfur", cof, grad_op).flatten(2)  # (n, Fn, 2m)
            bar_rows = (weight * a_near).sqrt() * (active > 0)
            jb = ddet * bar_rows[..., None]  # Jacobian of the barrier residuals (sign dropped)
            res_fit = sqrt_a[:, None, None] * (j - t_near)  # (n, Fn, r, c)
            g = torch.einsum("nfrc,fcu->nur", res_fit, fit_op).flatten(1)
            g = g - torch.einsum("nfu,nf->nu", jb, (weight * a_near).sqrt() * active)
            hess = hess_fit + jb.transpose(1, 2) @ jb
            diag = torch.diagonal(hess, dim1=1, dim2=2)
            hess.diagonal(dim1=1, dim2=2).add_(damping[:, None] * diag + 1e-12)
            step = torch.cholesky_solve(-g[..., None], torch.linalg.cholesky(hess))[..., 0]
            trial = x + step.view(n, m, 2) * (~done)[:, None, None]
            j_trial = jac_of(trial)
            e_trial = energy(j_trial, weight)
            better = (e_trial < e) & ~done
            done |= better & ((e - e_trial) <= _TOLERANCE * e)  # converged: a negligible gain
            x = torch.where(better[:, None, None], trial, x)
            e, j = torch.where(better, e_trial, e), torch.where(better[:, None, None, None], j_trial, j)
            damping = torch.where(better, damping / 3.0, damping * 10.0)
            done |= damping > 1e10  # no step lowers the energy: converged to rounding
            if bool(done.all()):
                break
        unfolded = not bool((jac_of(x).det() <= 0).any())
        if unfolded:
            break
        weight *= 10.0  # faces still folded: stiffen the barrier
    base.index_copy_(1, free, x)
    return unfolded


def _refine_lbfgs(base: Tensor, free_mask: Tensor, faces: Tensor, inverse: Tensor, target: Tensor, area: Tensor,
                  min_det: float, barrier_weight: float, max_iter: int, rounds: int) -> None:
    """The same energy over every free vertex of ``base`` (in place), L-BFGS rounds."""
    free = torch.nonzero(free_mask).flatten()
    x = base[:, free].clone().requires_grad_(True)
    weight = float(barrier_weight)

    def determinants() -> tuple[Tensor, Tensor]:
        j = jacobians(base.index_copy(1, free, x), inverse, faces)
        return j, j[..., 0, 0] * j[..., 1, 1] - j[..., 0, 1] * j[..., 1, 0]

    def energy() -> Tensor:
        j, det = determinants()
        fit = ((j - target) ** 2).sum((-1, -2))
        return (area * (fit + weight * torch.relu(min_det - det) ** 2)).sum()

    opt = torch.optim.LBFGS([x], max_iter=max_iter, history_size=LBFGS_HISTORY, line_search_fn="strong_wolfe",
                            tolerance_grad=1e-12)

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
    base.index_copy_(1, free, x.detach())
