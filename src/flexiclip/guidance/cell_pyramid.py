"""The target prior's squared norms on :class:`~flexiclip.render.cell_frames.CellFrames`.

Where neither the render nor the target differs from the background, the residual
``X − X_ref`` and the flow difference ``X_J − X_{J^P}`` are exactly zero. So the sums of
:func:`~flexiclip.guidance.pyramid_sums.pyramid_sums` need only the cells where the
render's samples fall or the target is not background: the finest level is a sum over
the cells, a coarse level box-averages the cells' residuals into its coarse grid
(:func:`box_average`: a C kernel on the CPU, else an ``index_add``) before the same
smoothing, and the flow score is a sum over the cells. The results equal the dense ones
to rounding. On the CPU the residual and both squared norms over the cells are one C pass, before
the coarse levels' box walks; the backward writes the norms' gradient in one pass and the
walks add the levels' into it (``box_average.c``'s ``residual_forward`` /
``residual_backward``), where the torch code makes about ten passes over ``(3, P)`` tensors.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import torch
from torch import Tensor
from torch.autograd.function import FunctionCtx

from flexiclip.guidance.pyramid_sums import smooth_binomial, squared_norm
from flexiclip.native.box_average import BoxKernel, box_kernel
from flexiclip.native.binding import check_backend, native_missing
from flexiclip.render.cell_frames import CellFrames

__all__ = ["box_average", "cell_pyramid_sums", "window_counts"]


def window_counts(length: int, factor: int, device: torch.device) -> Tensor:
    """``(⌈length / factor⌉,)`` pixels in each box of ``avg_pool2d(…, factor, ceil_mode=True)`` along an axis."""
    starts = torch.arange(0, length, factor, device=device)
    return torch.clamp(length - starts, max=factor)


class _BoxAverage(torch.autograd.Function):
    """:func:`box_average` in C (``box_average.c``), differentiable in the values."""

    @staticmethod
    def forward(ctx: FunctionCtx, values: Tensor, cells: Tensor, kernel: BoxKernel, frames: int, height: int,
                width: int, factor: int) -> Tensor:
        ctx.save_for_backward(cells)
        ctx.args = (kernel, values.shape[1], height, width, factor)  # type: ignore[attr-defined]
        return kernel.forward(cells, values.contiguous(), frames, height, width, factor)

    @staticmethod
    def backward(ctx: Any, d_coarse: Tensor) -> tuple[Tensor | None, ...]:
        (cells,) = ctx.saved_tensors
        kernel, num_values, height, width, factor = ctx.args
        return kernel.backward(cells, d_coarse.contiguous(), num_values, height, width, factor), *([None] * 6)


class _CellSums(torch.autograd.Function):
    """``‖r‖²``, ``‖rgb − ref‖²`` and the box averages of ``r = rgb − target`` (``box_average.c``), and back."""

    @staticmethod
    def forward(ctx: FunctionCtx, rgb: Tensor, target: Tensor, reference: Tensor | None, cells: Tensor,
                kernel: BoxKernel, frames: int, height: int, width: int,
                factors: tuple[int, ...]) -> tuple[Tensor, ...]:
        sums, coarse, residual = kernel.residual_forward(cells, rgb, target, reference, frames, height, width, factors)
        ctx.save_for_backward(rgb, residual, cells, *(() if reference is None else (reference,)))
        ctx.args = (kernel, height, width, factors, [t.shape for t in coarse])  # type: ignore[attr-defined]
        res, flow = (sums[k].to(rgb.dtype) for k in (0, 1))
        return res, flow, *coarse

    @staticmethod
    def backward(ctx: Any, g_res: Tensor | None, g_flow: Tensor | None,
                 *g_coarse: Tensor | None) -> tuple[Tensor | None, ...]:
        rgb, residual, cells, *reference = ctx.saved_tensors
        kernel, height, width, factors, shapes = ctx.args
        d_coarse = [rgb.new_zeros(shape) if g is None else g.contiguous() for g, shape in zip(g_coarse, shapes)]
        d_rgb = kernel.residual_backward(cells, rgb, residual, reference[0] if reference else None, height, width,
                                         factors, 0.0 if g_res is None else float(g_res),
                                         0.0 if g_flow is None else float(g_flow), d_coarse)
        return d_rgb, *([None] * 8)


def box_average(values: Tensor, cells: Tensor, frames: int, height: int, width: int, factor: int,
                backend: str = "auto") -> Tensor:
    """``(C, n·h·w)``: ``avg_pool2d(…, factor, ceil_mode=True)`` of the dense video of ``values`` at ``cells``.

    Parameters
    ----------
    values : Tensor
        ``(C, P)`` values at the cells; every other pixel of the ``(n, C, H, W)`` video is zero.
    cells : Tensor
        ``(P,)`` int64 distinct cells ``frame · H W + row · W + column``.
    frames, height, width : int
        ``n``, ``H``, ``W``.
    factor : int
        The box side; the grid is ``h = ⌈H / factor⌉`` by ``w = ⌈W / factor⌉``.
    backend : str
        ``auto`` (default): the C kernel of :mod:`flexiclip.native.box_average` where it runs,
        else torch; ``native`` (or ``RuntimeError``); ``torch``. The same values to rounding.

    Returns
    -------
    Tensor
        ``(C, n·h·w)``, differentiable in ``values``.
    """
    check_backend(backend)
    kernel = None if backend == "torch" else box_kernel(values.dtype, values.device)
    if kernel is not None:
        apply: Callable[..., Tensor] = _BoxAverage.apply
        return apply(values, cells.to(torch.int64).contiguous(), kernel, frames, height, width, factor)
    native_missing(backend, "box-average kernel", f"{values.dtype} on {values.device}")
    frame = torch.div(cells, height * width, rounding_mode="floor")
    pixel = cells - frame * (height * width)
    row = torch.div(pixel, width, rounding_mode="floor")
    col = pixel - row * width
    rows = window_counts(height, factor, values.device)
    cols = window_counts(width, factor, values.device)
    h, w = rows.numel(), cols.numel()
    box_row, box_col = torch.div(row, factor, rounding_mode="floor"), torch.div(col, factor, rounding_mode="floor")
    box = (frame * h + box_row) * w + box_col
    share = 1.0 / (rows.index_select(0, box_row) * cols.index_select(0, box_col)).to(values.dtype)
    return values.new_zeros(values.shape[0], frames * h * w).index_add(1, box, values * share)


def _level_sum(coarse: Tensor, frames: int, height: int, width: int, factor: int) -> Tensor:
    """``‖P_f (X − X_ref)‖²`` of a level's ``(3, n·h·w)`` box averages: smoothed, times ``factor``."""
    h, w = -(-height // factor), -(-width // factor)
    return squared_norm(smooth_binomial(coarse.view(3, frames, h, w).transpose(0, 1)) * factor)


def cell_pyramid_sums(frames: CellFrames, target: Tensor, factors: Sequence[int],
                      reference: CellFrames | None = None, backend: str = "auto") -> tuple[Tensor, Tensor]:
    """:func:`~flexiclip.guidance.pyramid_sums.pyramid_sums` of the dense video of ``frames``.

    Parameters
    ----------
    frames : CellFrames
        The render at its cells (differentiable ``rgb``); background elsewhere.
    target : Tensor
        ``(3, n·H·W)`` the whole target video, channel-major (read at ``frames.cells``); it
        must equal the background at every
        other cell of the video.
    factors : sequence of int
        Pyramid factors (1: the frames themselves).
    reference : CellFrames | None
        ``X_{J^P}`` at the same cells (a constant), or ``None``.
    backend : str
        ``auto`` (default): the fused C passes (``box_average.c``) where they run, else torch;
        ``native`` (or ``RuntimeError``); ``torch``. The same sums and gradients to rounding (the
        C walk sums in float64).

    Returns
    -------
    tuple of Tensor
        ``(L,)`` the sums ``‖P_f (X − X_ref)‖²`` and ``()`` ``‖X − X_{J^P}‖²`` (zero without a reference).
    """
    check_backend(backend)
    n, _, height, width = frames.shape
    rgb = frames.rgb
    coarse_factors = tuple(int(f) for f in factors if f > 1)
    if target.ndim != 2 or target.shape[1] != n * height * width:
        raise ValueError(f"target must be the (3, {n * height * width}) video, got {tuple(target.shape)}")
    kernel = None if backend == "torch" or target.requires_grad else box_kernel(rgb.dtype, rgb.device)
    if kernel is not None and rgb.ndim == 2:
        ref = None if reference is None else reference.rgb.detach().to(rgb.dtype).contiguous()
        apply: Callable[..., tuple[Tensor, ...]] = _CellSums.apply
        res, flow, *levels_out = apply(rgb.contiguous(), target.detach().to(rgb.dtype).contiguous(), ref,
                                   frames.cells.to(torch.int64).contiguous(), kernel, n, height, width, coarse_factors)
        levels, fused = iter(levels_out), []
        for factor in factors:
            if factor <= 1:
                fused.append(res)
                continue
            fused.append(_level_sum(next(levels), n, height, width, factor))
        return torch.stack(fused), flow if reference is not None else rgb.new_zeros(())
    native_missing(backend, "residual kernel", f"{rgb.dtype} on {rgb.device}")
    residual = frames.rgb - target.index_select(1, frames.cells)  # (3, P)
    sums = []
    for factor in factors:
        if factor <= 1:
            sums.append(squared_norm(residual))
            continue
        coarse = box_average(residual, frames.cells, n, height, width, factor, backend)
        sums.append(_level_sum(coarse, n, height, width, factor))
    flow = residual.new_zeros(()) if reference is None else squared_norm(frames.rgb - reference.rgb.detach())
    return torch.stack(sums), flow
