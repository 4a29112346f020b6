"""``base + x · Wᵀ`` added into ``base`` in place, with a backward in the BLAS's fast orientation.

Adding a product into a fresh tensor saves allocating and filling the output again. Written
as ``base.view(...).addmm_(...)`` it would cost more than it saves: autograd records an
in-place change of a view as ``CopySlices``, whose backward clones the whole gradient.
:func:`addmm_into` is one node instead, whose ``base`` gradient is the output's.

For a narrow ``x`` (the temporal module's tokens carry 4 columns of a Jacobian beside their
context, so a projection's state part is ``(M, 4) · (4, n)``, ``M`` = frames × faces),
autograd's ``addmm`` backward would compute ``d x = d y · W``, an ``(M, n) · (n, 4)`` product
with a 4-column output, and ``d W = d yᵀ · x``, one with a 4-column right factor: on the
CPU's BLAS both run several times slower than the same products transposed
(``(Wᵀ · d yᵀ)ᵀ``, ``(xᵀ · d y)ᵀ``: 1.6 ms against 0.36 ms for ``M = 43 584``, ``n = 32``, one
thread), so those are what the backward computes for ``k ≤`` :data:`NARROW`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import Tensor
from torch.autograd.function import FunctionCtx

__all__ = ["NARROW", "addmm_into"]

#: Widths of ``x`` up to which the backward's products are computed transposed.
NARROW = 8


class _AddmmInto(torch.autograd.Function):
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
        narrow = x.shape[1] <= NARROW
        d_x = d_weight = None
        if need_x:  # (M, k), in the input's batch shape (a transposed view when narrow)
            d_x = (torch.mm(weight.t(), rows.t()).t() if narrow else torch.mm(rows, weight)).unflatten(
                0, grad.shape[:-1])
        if need_weight:  # (n, k)
            d_weight = torch.mm(x.t(), rows).t() if narrow else torch.mm(rows.t(), x)
        return (grad if need_base else None), d_x, d_weight


def addmm_into(base: Tensor, x: Tensor, weight: Tensor) -> Tensor:
    """``base + x · weightᵀ``, written into ``base``.

    Parameters
    ----------
    base : Tensor
        ``(..., n)`` contiguous; overwritten with the result (pass a tensor nothing else
        reads, e.g. a fresh broadcast sum). Autograd allows it when ``base``'s own
        backward does not need its value (a sum's does not).
    x : Tensor
        ``(..., k)`` with ``base``'s batch shape.
    weight : Tensor
        ``(n, k)`` (a linear layer's columns for ``x``).

    Returns
    -------
    Tensor
        ``base`` itself, ``(..., n)``; differentiable in all three inputs (``d x`` of a narrow
        ``x`` comes back as a transposed view).
    """
    if (weight.ndim != 2 or base.shape[:-1] != x.shape[:-1] or base.shape[-1] != weight.shape[0]
            or x.shape[-1] != weight.shape[1] or not base.is_contiguous()):
        raise ValueError(f"addmm_into: base {tuple(base.shape)}, x {tuple(x.shape)} and weight "
                         f"{tuple(weight.shape)} do not make a contiguous (..., n) + (..., k) · (n, k)ᵀ")
    apply: Callable[..., Tensor] = _AddmmInto.apply
    return apply(base, x, weight)
