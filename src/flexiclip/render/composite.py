"""The renderer's frame buffer: channel-major scatter targets and the composite over the background.

:func:`channel_base` and :func:`channel_rows` place every sample's four channels in one
flat ``(n, 4, H, W)`` buffer, so that all samples (and the front-to-back composite of
overlapping ones) are one scatter each. :func:`composite_over` turns that premultiplied
buffer into the RGB frames over the background and the coverage, as one autograd node:
on video-sized tensors (``24 × 4 × 256²``) each elementwise pass costs milliseconds,
and autograd's version (two clamps, a product, a sum, two slice gradients into zeroed
buffers) makes about twice the passes of the hand-written backward. On the CPU the
composite and its backward are one C pass each (:mod:`flexiclip.native.composite`, the
same roundings); the torch code is the fallback.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import Tensor
from torch.autograd.function import FunctionCtx

from flexiclip.native.binding import check_backend, native_missing
from flexiclip.native.composite import CompositeKernel, composite_kernel

__all__ = ["channel_base", "channel_rows", "composite_over"]


def channel_base(target: Tensor, pixels: int) -> Tensor:
    """``(S,)`` flat index of channel 0 of ``(S,)`` cells ``frame · H W + pixel`` in an ``(n, 4, H, W)`` buffer.

    Channel ``c`` of cell ``i`` lies at ``i + (3 · frame + c) · H W`` (``pixels = H W``):
    at ``channel_base + c · H W``.
    """
    return target + 3 * pixels * torch.div(target, pixels, rounding_mode="floor")


def channel_rows(base: Tensor, stride: int) -> Tensor:
    """``(4, S)`` flat indices ``base + c · stride`` of the four channels of ``(S,)`` channel-0 indices."""
    return base[None] + stride * torch.arange(4, device=base.device)[:, None]



def _blend(prem: Tensor, bg: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """``rgb, alpha`` and the unclamped ``c + (1 − alpha) · bg`` of ``prem`` over ``bg`` ``(1, 3, 1, 1)``."""
    alpha = prem[:, 3:].clamp(0.0, 1.0)
    pre = prem[:, :3] + (1.0 - alpha) * bg
    return pre.clamp(0.0, 1.0), alpha, pre


class _CompositeOver(torch.autograd.Function):
    """``alpha = clamp(a, 0, 1)``, ``rgb = clamp(c + (1 − alpha) · bg, 0, 1)`` with a fused backward."""

    @staticmethod
    def forward(ctx: FunctionCtx, prem: Tensor, background: Tensor) -> tuple[Tensor, Tensor]:
        bg = background.to(prem.dtype).view(1, 3, 1, 1)
        rgb, alpha, pre = _blend(prem, bg)
        # gradients pass where the clamps did not bite (as torch.clamp's: min <= x <= max)
        ctx.save_for_backward(rgb == pre, alpha == prem[:, 3:], bg)
        return rgb, alpha

    @staticmethod
    def backward(ctx: Any, grad_rgb: Tensor | None, grad_alpha: Tensor | None) -> tuple[Tensor | None, None]:
        rgb_open, alpha_open, bg = ctx.saved_tensors
        n, _, height, width = rgb_open.shape
        grad = bg.new_empty(n, 4, height, width)
        if grad_rgb is None:
            grad[:, :3] = 0.0
            d_alpha = torch.zeros_like(grad[:, 3:])
        else:
            d_rgb = torch.where(rgb_open, grad_rgb, 0.0)
            grad[:, :3] = d_rgb
            # d rgb / d alpha = −bg (per channel): one product over the channels
            d_alpha = -torch.matmul(bg.view(1, 1, 3), d_rgb.view(n, 3, -1)).view(n, 1, height, width)
        if grad_alpha is not None:
            d_alpha = d_alpha + grad_alpha
        grad[:, 3:] = torch.where(alpha_open, d_alpha, 0.0)
        return grad, None


class _CompositeNative(torch.autograd.Function):
    """:class:`_CompositeOver` as the C kernel's passes (``composite.c``); its inputs are saved, not masks."""

    @staticmethod
    def forward(ctx: FunctionCtx, prem: Tensor, bg: Tensor, kernel: CompositeKernel) -> tuple[Tensor, Tensor]:
        ctx.save_for_backward(prem, bg)
        ctx.kernel = kernel  # type: ignore[attr-defined]
        return kernel.forward(prem, bg)

    @staticmethod
    def backward(ctx: Any, grad_rgb: Tensor | None, grad_alpha: Tensor | None) -> tuple[Tensor | None, None, None]:
        prem, bg = ctx.saved_tensors
        g_rgb = None if grad_rgb is None else grad_rgb.contiguous()
        g_alpha = None if grad_alpha is None else grad_alpha.contiguous()
        return ctx.kernel.backward(prem, bg, g_rgb, g_alpha), None, None


def composite_over(prem: Tensor, background: Tensor, backend: str = "auto") -> tuple[Tensor, Tensor]:
    """Premultiplied ``(n, 4, H, W)`` RGBA over ``background`` ``(3,)``: RGB and coverage.

    Parameters
    ----------
    prem : Tensor
        ``(n, 4, H, W)`` premultiplied RGBA.
    background : Tensor
        ``(3,)`` RGB.
    backend : str
        ``auto`` (default): one C pass each way (:mod:`flexiclip.native.composite`) where it
        runs, else torch; ``native`` (or ``RuntimeError``); ``torch``. The same values and
        gradients (the same roundings).

    Returns
    -------
    tuple of Tensor
        ``rgb`` ``(n, 3, H, W)`` and ``alpha`` ``(n, 1, H, W)``, both clamped to ``[0, 1]``;
        differentiable in ``prem`` (the same gradients as the elementwise formulation).
    """
    check_backend(backend)
    kernel = None if backend == "torch" else composite_kernel(prem.dtype, prem.device)
    if kernel is not None and prem.ndim == 4 and prem.shape[1] == 4:
        bg = background.to(device=prem.device, dtype=prem.dtype).contiguous().view(3)
        if not (prem.requires_grad and torch.is_grad_enabled()):
            return kernel.forward(prem.contiguous(), bg)
        native: Callable[..., tuple[Tensor, Tensor]] = _CompositeNative.apply
        return native(prem.contiguous(), bg, kernel)
    native_missing(backend, "composite kernel", f"{prem.dtype} on {prem.device}")
    if not (prem.requires_grad and torch.is_grad_enabled()):
        rgb, alpha, _ = _blend(prem, background.to(prem.dtype).view(1, 3, 1, 1))
        return rgb, alpha
    apply: Callable[..., tuple[Tensor, Tensor]] = _CompositeOver.apply
    return apply(prem, background)

