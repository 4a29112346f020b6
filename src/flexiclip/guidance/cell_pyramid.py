"""The target prior's squared norms on :class:`~flexiclip.render.cell_frames.CellFrames`.

Where neither the render nor the target differs from the background, the residual
``X − X_ref`` and the flow difference ``X_J − X_{J^P}`` are exactly zero. So the sums of
:func:`~flexiclip.guidance.pyramid_sums.pyramid_sums` need only the cells where the
render's samples fall or the target is not background: the finest level is a sum over
the cells, a coarse level box-averages the cells' residuals into its coarse grid (an
``index_add``) before the same smoothing, and the flow score is a sum over the cells.
Plain autograd on ``(3, P)`` tensors; the results equal the dense ones to rounding.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

from flexiclip.guidance.pyramid_sums import smooth_binomial
from flexiclip.render.cell_frames import CellFrames

__all__ = ["cell_pyramid_sums", "window_counts"]


def window_counts(length: int, factor: int, device: torch.device) -> Tensor:
    """``(⌈length / factor⌉,)`` pixels in each box of ``avg_pool2d(…, factor, ceil_mode=True)`` along an axis."""
    starts = torch.arange(0, length, factor, device=device)
    return torch.clamp(length - starts, max=factor)


def cell_pyramid_sums(frames: CellFrames, target: Tensor, factors: Sequence[int],
                      reference: CellFrames | None = None) -> tuple[Tensor, Tensor]:
    """:func:`~flexiclip.guidance.pyramid_sums.pyramid_sums` of the dense video of ``frames``.

    Parameters
    ----------
    frames : CellFrames
        The render at its cells (differentiable ``rgb``); background elsewhere.
    target : Tensor
        ``(3, P)`` the target at ``frames.cells``; it must equal the background at every
        other cell of the video.
    factors : sequence of int
        Pyramid factors (1: the frames themselves).
    reference : CellFrames | None
        ``X_{J^P}`` at the same cells (a constant), or ``None``.

    Returns
    -------
    tuple of Tensor
        ``(L,)`` the sums ``‖P_f (X − X_ref)‖²`` and ``()`` ``‖X − X_{J^P}‖²`` (zero without a reference).
    """
    n, _, height, width = frames.shape
    residual = frames.rgb - target  # (3, P)
    sums = []
    frame = torch.div(frames.cells, height * width, rounding_mode="floor")
    pixel = frames.cells - frame * (height * width)
    row = torch.div(pixel, width, rounding_mode="floor")
    col = pixel - row * width
    for factor in factors:
        if factor <= 1:
            sums.append(residual.square().sum())
            continue
        rows = window_counts(height, factor, residual.device)
        cols = window_counts(width, factor, residual.device)
        h, w = rows.numel(), cols.numel()
        box_row, box_col = torch.div(row, factor, rounding_mode="floor"), torch.div(col, factor, rounding_mode="floor")
        box = (frame * h + box_row) * w + box_col
        share = 1.0 / (rows.index_select(0, box_row) * cols.index_select(0, box_col)).to(residual.dtype)
        coarse = residual.new_zeros(3, n * h * w).index_add(1, box, residual * share)
        level = smooth_binomial(coarse.view(3, n, h, w).transpose(0, 1)) * factor
        sums.append(level.square().sum())
    flow = residual.new_zeros(()) if reference is None else (frames.rgb - reference.rgb.detach()).square().sum()
    return torch.stack(sums), flow
