"""The target prior's squared norms, with a hand-written backward (one autograd node).

:class:`~flexiclip.guidance.target.TargetGuidance` needs, for a rendered video ``X``
``(N, C, H, W)``, a target ``X_ref`` and optionally a reference ``X_{J^P}``:

* ``‖P_f (X − X_ref)‖²`` for every pyramid factor ``f`` (:func:`pyramid_level`: ``P_1 = I``;
  otherwise a box average by ``f``, a 3×3 binomial smoothing and a factor ``f``);
* ``‖X − X_{J^P}‖²`` (the flow score).

All are quadratic in ``X``, so their gradients are ``2 P_fᵀ P_f (X − X_ref)`` and
``2 (X − X_{J^P})``. Written as autograd's elementwise graph (differences, squares, sums,
their backward, and a full-size ``avg_pool2d`` backward per level) they cost about 25
passes over video-sized tensors a step (``24 × 3 × 256²`` floats, ~4 ms each here); this
node makes about 8: it keeps the two differences, computes each coarse level's gradient on
the small coarse grid in the forward, and its backward adds everything into one buffer.
The values and gradients are those of the elementwise formulation (to rounding).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor

__all__ = ["pyramid_level", "pyramid_sums", "smooth_binomial", "squared_norm"]


def pyramid_level(video: Tensor, factor: int) -> Tensor:
    """One level of the target prior's pyramid: ``(N, C, H, W)`` → ``(N, C, ⌈H/f⌉, ⌈W/f⌉)``.

    Box-average by ``factor``, then smooth with the 3×3 binomial kernel (edges
    replicated), times ``factor`` so that squared norms stay on the scale of the
    full-resolution frames. ``factor = 1`` returns ``video`` itself. Linear in
    ``video``: a squared norm of it is a Gaussian prior.
    """
    if factor <= 1:
        return video
    return smooth_binomial(F.avg_pool2d(video, factor, ceil_mode=True)) * factor


def _binomial_passes(padded: Tensor) -> Tensor:
    """The separable ``[1, 2, 1] / 4`` passes along the last two axes of a padded ``(..., h + 2, w + 2)``."""
    rows = padded[..., :-2] + padded[..., 2:] + 2 * padded[..., 1:-1]  # (..., h + 2, w)
    return (rows[..., :-2, :] + rows[..., 2:, :] + 2 * rows[..., 1:-1, :]) * (1 / 16)


def _binomial_adjoint(grad: Tensor) -> Tensor:
    """The passes' adjoint: ``(..., h, w)`` → ``(..., h + 2, w + 2)``, added in place into one buffer each."""
    g = grad * (1 / 16)
    rows = g.new_zeros(*g.shape[:-2], g.shape[-2] + 2, g.shape[-1])
    rows[..., :-2, :] += g
    rows[..., 2:, :] += g
    rows[..., 1:-1, :].add_(g, alpha=2)
    padded = g.new_zeros(*g.shape[:-2], g.shape[-2] + 2, g.shape[-1] + 2)
    padded[..., :-2] += rows
    padded[..., 2:] += rows
    padded[..., 1:-1].add_(rows, alpha=2)
    return padded


class _SmoothBinomial(torch.autograd.Function):
    """:func:`smooth_binomial` as one node: autograd's version makes a zeroed full-size gradient
    for each of its six slices and adds them up; this backward adds into two buffers."""

    @staticmethod
    def forward(ctx: Any, coarse: Tensor) -> Tensor:
        ctx.save_for_backward(coarse)
        return _binomial_passes(F.pad(coarse, (1, 1, 1, 1), mode="replicate"))

    @staticmethod
    def backward(ctx: Any, grad: Tensor) -> Tensor:
        (coarse,) = ctx.saved_tensors
        padded = _binomial_adjoint(grad.contiguous())
        result: Tensor = torch.ops.aten.replication_pad2d_backward(padded, coarse, [1, 1, 1, 1])
        return result


def smooth_binomial(coarse: Tensor) -> Tensor:
    """The 3×3 binomial smoothing of ``(N, C, h, w)`` with replicated edges.

    The kernel ``[1, 2, 1]ᵀ [1, 2, 1] / 16`` is separable: a pass along the rows, then one
    along the columns, as sums of shifted slices. On the CPU that is 2–2.5x faster, forward
    and backward, than the depthwise ``conv2d`` it equals (5.4 against 2.4 ms at
    ``(24, 3, 64, 64)``, 1 thread). One autograd node (:class:`_SmoothBinomial`) whose
    backward is the passes' adjoint, then replicate padding's.
    """
    if not (coarse.requires_grad and torch.is_grad_enabled()) or coarse.ndim != 4:
        return _binomial_passes(F.pad(coarse, (1, 1, 1, 1), mode="replicate"))
    apply: Callable[..., Tensor] = _SmoothBinomial.apply
    return apply(coarse)


def _dot(a: Tensor) -> Tensor:
    """``‖a‖²`` in one pass over ``a`` (no squared temporary)."""
    flat = a.reshape(-1)
    return torch.dot(flat, flat)


class _SquaredNorm(torch.autograd.Function):
    @staticmethod
    def forward(ctx: Any, x: Tensor) -> Tensor:
        ctx.save_for_backward(x)
        return _dot(x)

    @staticmethod
    def backward(ctx: Any, grad: Tensor) -> Tensor:
        (x,) = ctx.saved_tensors
        return x * (2 * grad)


def squared_norm(x: Tensor) -> Tensor:
    """``‖x‖²`` (a ``()`` tensor) as one autograd node: one pass forward, one backward.

    ``x.square().sum()`` makes two passes forward (and a temporary) and three backward
    (``pow``'s gradient takes ``x¹`` and two products); on video-sized tensors each pass counts.
    """
    apply: Callable[..., Tensor] = _SquaredNorm.apply
    return apply(x)


class _PyramidSums(torch.autograd.Function):
    """``(‖P_f r‖²)_f`` and ``‖d‖²`` of ``r = X − X_ref``, ``d = X − X_{J^P}``, with a fused backward."""

    @staticmethod
    def forward(ctx: Any, video: Tensor, target: Tensor, reference: Tensor | None,
                factors: tuple[int, ...]) -> tuple[Tensor, Tensor]:
        residual = video - target
        sums: list[Tensor] = []
        coarse_grads: list[Tensor | None] = []
        for factor in factors:
            if factor <= 1:
                sums.append(_dot(residual))
                coarse_grads.append(None)
                continue
            # the level's gradient on its coarse grid, ∂‖P_f r‖²/∂(avg_pool r), while the grid is small
            with torch.enable_grad():
                coarse = F.avg_pool2d(residual, factor, ceil_mode=True).requires_grad_(True)
                level = squared_norm(smooth_binomial(coarse) * factor)
                (grad,) = torch.autograd.grad(level, coarse)
            sums.append(level.detach())
            coarse_grads.append(grad)
        difference = None if reference is None else video - reference
        flow = video.new_zeros(()) if difference is None else _dot(difference)
        if difference is None:
            ctx.mark_non_differentiable(flow)
        ctx.factors = factors
        ctx.coarse_grads = coarse_grads
        ctx.save_for_backward(residual, difference)
        return torch.stack(sums), flow

    @staticmethod
    def backward(ctx: Any, grad_sums: Tensor, grad_flow: Tensor) -> tuple[Tensor, None, None, None]:
        residual, difference = ctx.saved_tensors
        fine = [i for i, f in enumerate(ctx.factors) if f <= 1]
        # 2 P_1ᵀ P_1 r = 2 r, for every level of factor 1 at once
        grad = residual * (2.0 * grad_sums[fine].sum()) if fine else torch.zeros_like(residual)
        if difference is not None:
            grad.add_(difference * (2.0 * grad_flow))
        for i, (factor, coarse_grad) in enumerate(zip(ctx.factors, ctx.coarse_grads)):
            if coarse_grad is None:
                continue
            # avg_poolᵀ of the coarse gradient: every pixel of a cell gets its share
            grad.add_(torch.ops.aten.avg_pool2d_backward(coarse_grad * grad_sums[i], residual, [factor, factor],
                                                         [factor, factor], [0, 0], True, True, None))
        return grad, None, None, None


def pyramid_sums(video: Tensor, target: Tensor, factors: Sequence[int],
                 reference: Tensor | None = None) -> tuple[Tensor, Tensor]:
    """The target prior's squared norms of ``video`` (differentiable in ``video`` only).

    Parameters
    ----------
    video : Tensor
        ``(N, C, H, W)`` rendered frames ``X``.
    target : Tensor
        ``(N, C, H, W)`` target ``X_ref`` (a constant).
    factors : sequence of int
        Pyramid factors ``f`` (1: the frames themselves; see :func:`pyramid_level`).
    reference : Tensor | None
        ``(N, C, H, W)`` reference ``X_{J^P}`` of the flow score (a constant), or ``None``.

    Returns
    -------
    tuple of Tensor
        ``(L,)`` the sums ``‖P_f (X − X_ref)‖²`` in the order of ``factors``, and ``()``
        ``‖X − X_{J^P}‖²`` (zero without a reference).
    """
    ref = None if reference is None else reference.detach()
    out: tuple[Tensor, Tensor] = _PyramidSums.apply(video, target.detach(), ref, tuple(int(f) for f in factors))
    return out
