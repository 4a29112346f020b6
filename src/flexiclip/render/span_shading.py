"""The renderer's texture reads, scattered into the output: one autograd op over all spans.

Each covered sample maps through its triangle's affine map to an atlas grid point, is
read bilinearly (``grid_sample``: ``align_corners=False``, zero padding) and added,
divided by ``ss²``, into a flat output buffer. :func:`shade_spans` runs the C kernel of
:mod:`flexiclip.native.shade` where it can (float32/float64 on the CPU), with a hand-written
backward that sums each span's gradient of its map; elsewhere, the same reads and
scatter in torch.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import Tensor
from torch.autograd.function import FunctionCtx

from flexiclip.native.shade import ShadeKernel, shade_kernel
from flexiclip.native.binding import check_backend, native_missing
from flexiclip.render.composite import channel_rows
from flexiclip.render.rasterize import Coverage
from flexiclip.render.texture_atlas import sample_atlas

__all__ = ["shade_spans"]


class _ShadeSpans(torch.autograd.Function):
    """Forward and backward in C (``shade.c``); differentiable in ``grid`` only."""

    @staticmethod
    def forward(ctx: FunctionCtx, grid: Tensor, kernel: ShadeKernel, spans: tuple[Tensor, ...], base: Tensor,
                atlas: Tensor, k: float, inv_ss2: float, cstride: int, length: int) -> Tensor:
        grid = grid.contiguous()
        out = grid.new_zeros(length)  # the kernel skips samples left out (base < 0)
        kernel.forward(spans, base, grid, atlas, k, inv_ss2, cstride, out)
        ctx.save_for_backward(grid)
        ctx.args = (kernel, spans, base, atlas, k, inv_ss2, cstride)  # type: ignore[attr-defined]
        return out

    @staticmethod
    def backward(ctx: Any, d_out: Tensor) -> tuple[Tensor | None, ...]:
        (grid,) = ctx.saved_tensors
        kernel, spans, base, atlas, k, inv_ss2, cstride = ctx.args
        d_grid = kernel.backward(spans, base, grid, atlas, k, inv_ss2, cstride, d_out.contiguous())
        return (d_grid, *([None] * 8))


def _shade_torch(grid: Tensor, cov: Coverage, base: Tensor, cstride: int, atlas: Tensor, k: float, ss: int,
                 length: int) -> Tensor:
    """The same as the kernel, in torch ops (autograd differentiates them)."""
    dtype = grid.dtype
    st, span = cov.span_tri, cov.sample_span
    yc = (cov.span_row.to(dtype) + 0.5) / k
    ga = grid.index_select(1, st)  # (6, R)
    icpt_x = ga[0] * (0.5 / k) + ga[1] * yc + ga[2]
    icpt_y = ga[3] * (0.5 / k) + ga[4] * yc + ga[5]
    colf = cov.col.to(dtype)
    gx = torch.addcmul(icpt_x.index_select(0, span), (ga[0] / k).index_select(0, span), colf)
    gy = torch.addcmul(icpt_y.index_select(0, span), (ga[3] / k).index_select(0, span), colf)
    vals = sample_atlas(atlas, gx, gy)  # (4, S)
    flat = channel_rows(base, cstride)
    flat[:, base < 0] = length  # an element past the buffer's end: left out
    out = vals.new_zeros(length + 1).index_add_(0, flat.flatten(), vals.flatten(), alpha=1.0 / (ss * ss))
    return out[:-1]


def shade_spans(grid: Tensor, cov: Coverage, base: Tensor, cstride: int, atlas: Tensor, k: float, ss: int,
                length: int, backend: str = "auto") -> Tensor:
    """Every sample's texture read, scattered into a flat buffer.

    Parameters
    ----------
    grid : Tensor
        ``(6, T)`` maps from sample-pixel canvas coordinates to atlas grid coordinates.
    cov : Coverage
        The samples (spans of ``T`` triangles).
    base : Tensor
        ``(S,)`` int64 flat index of each sample's channel 0; channel ``c`` goes to
        ``base + c · cstride``. A negative ``base`` leaves the sample out.
    cstride : int
        Distance between a sample's channels in the buffer.
    atlas : Tensor
        ``(1, 4, Ha, Wa)`` premultiplied RGBA atlas (no gradient).
    k : float
        Sample pixels per canvas unit.
    ss : int
        Supersampling factor: each read is divided by ``ss²``.
    length : int
        Size of the buffer.
    backend : str
        ``auto`` (default): the C kernel where it runs, else torch; ``native`` or ``torch``.

    Returns
    -------
    Tensor
        ``(length,)`` in ``grid``'s dtype, differentiable in ``grid``. It is the autograd
        node's own output (no view of a larger buffer), so its gradient reaches the
        kernel's backward without a copy.
    """
    check_backend(backend)
    kernel = None
    if backend != "torch" and not atlas.requires_grad:
        kernel = shade_kernel(grid.dtype, grid.device)
    if kernel is None:
        native_missing(backend, "shading kernel", f"{grid.dtype} on {grid.device}, a texture that needs a gradient")
        return _shade_torch(grid, cov, base, cstride, atlas, k, ss, length)
    spans = (cov.span_tri, cov.span_row, cov.span_c0, cov.span_len, cov.span_start)
    texels = atlas[0].to(grid.dtype).permute(1, 2, 0).contiguous()  # (Ha, Wa, 4): a view of a channels-last atlas
    apply: Callable[..., Tensor] = _ShadeSpans.apply
    return apply(grid, kernel, tuple(t.contiguous() for t in spans), base.contiguous(), texels, float(k),
                 1.0 / (ss * ss), int(cstride), int(length))
