"""``base + x · Wᵀ`` for a narrow ``x`` (a few columns), with a backward in the BLAS's fast orientation.

The temporal module's tokens carry 4 columns of a Jacobian beside their context, so each
projection's state part is ``(M, 4) · (4, n)`` with ``M`` = frames × faces. Autograd's
``addmm`` backward computes ``d x = d y · W``, an ``(M, n) · (n, 4)`` product whose output has
4 columns, and ``d W = d yᵀ · x``, one with a 4-column right factor: on the CPU's BLAS
both run several times slower than the same products transposed (``(Wᵀ · d yᵀ)ᵀ``,
``(xᵀ · d y)ᵀ``: 1.6 ms against 0.36 ms for ``M = 43 584``, ``n = 32``, one thread).
:func:`narrow_addmm` computes those instead, and adds the product into ``base`` in
place (the caller's fresh tensor) rather than into a new one.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import Tensor
from torch.autograd.function import FunctionCtx

__all__ = ["narrow_addmm"]


class _NarrowAddmm(torch.autograd.Function):
    @staticmethod
    def forward(ctx: FunctionCtx, base: Tensor, x: Tensor, weight: Tensor) -> Tensor:
        x = x.reshape(-1, x.shape[-1])
        ctx.save_for_backward(x, weight)
        ctx.mark_dirty(base)
        base.view(-1, base.shape[-1]).addmm_(x, weight.t())
        return base

    @staticmethod
    def backward(ctx: Any, grad: Tensor) -> tuple[Tensor | None, ...]:
        x, weight = ctx.saved_tensors
        need_base, need_x, need_weight = ctx.needs_input_grad
        rows = grad.contiguous().view(-1, grad.shape[-1])
        d_x = None
        if need_x:  # (M, k): a transposed view, in the input's batch shape
            d_x = torch.mm(weight.t(), rows.t()).t().unflatten(0, grad.shape[:-1])
        d_weight = torch.mm(x.t(), rows).t() if need_weight else None  # (n, k)
        return (grad if need_base else None), d_x, d_weight


def narrow_addmm(base: Tensor, x: Tensor, weight: Tensor) -> Tensor:
    """``base + x · weightᵀ``, written into ``base``.

    Parameters
    ----------
    base : Tensor
        ``(..., n)`` contiguous; overwritten with the result (pass a tensor nothing else
        reads, e.g. a fresh broadcast sum). Autograd allows it when ``base``'s own
        backward does not need its value (a sum's does not).
    x : Tensor
        ``(..., k)`` with ``base``'s batch shape, ``k`` small.
    weight : Tensor
        ``(n, k)`` (a linear layer's columns for ``x``).

    Returns
    -------
    Tensor
        ``base`` itself, ``(..., n)``; differentiable in all three inputs (``d x`` comes back
        as a transposed view).
    """
    if (weight.ndim != 2 or base.shape[:-1] != x.shape[:-1] or base.shape[-1] != weight.shape[0]
            or x.shape[-1] != weight.shape[1] or not base.is_contiguous()):
        raise ValueError(f"narrow_addmm: base {tuple(base.shape)}, x {tuple(x.shape)} and weight "
                         f"{tuple(weight.shape)} do not make a contiguous (..., n) + (..., k) · (n, k)ᵀ")
    apply: Callable[..., Tensor] = _NarrowAddmm.apply
    return apply(base, x, weight)
