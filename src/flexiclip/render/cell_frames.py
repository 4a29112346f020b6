"""Frames kept only at the pixels that can differ from the background ("cells").

A character covers a small part of its canvas: Pip's samples fill about 8 % of each
frame at 256². :meth:`~flexiclip.render.mesh_renderer.MeshRenderer.render_pair_cells`
renders into a compact buffer of the output cells its samples touch (plus cells the
caller must keep, such as where a target video differs from the background) instead of
the full ``(N, 4, H, W)`` frame buffer. Every other pixel is exactly the background, so a
loss that is zero where both the render and its target are background (the target prior)
is the same computed on the cells alone, with a tenth of the memory traffic.

A cell is ``frame · H W + row · W + column`` of an ``(N, H, W)`` video.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from flexiclip.native import cell_slots as native
from flexiclip.native.binding import check_backend, native_missing
from flexiclip.render.rasterize import Coverage

__all__ = ["CellFrames", "cell_slots", "sample_cells", "sample_slots"]


@dataclass
class CellFrames:
    """Rendered frames at some cells; every other pixel is the background.

    Attributes
    ----------
    cells : Tensor
        ``(P,)`` int64 sorted distinct cells ``frame · H W + row · W + column``.
    rgb : Tensor
        ``(3, P)`` composited colour of each cell, in [0, 1].
    alpha : Tensor
        ``(1, P)`` coverage of each cell.
    shape : tuple of int
        ``(N, 3, H, W)``: the dense video these cells belong to.
    """

    cells: Tensor
    rgb: Tensor
    alpha: Tensor
    shape: tuple[int, int, int, int]


def sample_cells(cov: Coverage, faces: int, height: int, width: int, supersample: int,
                 backend: str = "auto") -> Tensor:
    """``(S,)`` int64 output cell of each sample of ``cov`` (triangle ``frame · faces + face``).

    A sample on sample row ``r`` and column ``c`` of frame ``f`` lies in cell
    ``(f H + r // ss) W + c // ss``. ``backend``: ``auto`` (the C kernel where it runs),
    ``native`` or ``torch``; both give the same cells.
    """
    check_backend(backend)
    if backend != "torch":
        spans = (cov.span_tri, cov.span_row, cov.span_c0, cov.span_len, cov.span_start)
        fast = native.sample_cells(spans, cov.num_samples, faces, height, width, supersample)
        if fast is not None:
            return fast
        native_missing(backend, "cell kernel", f"on {cov.col.device}")
    frame = torch.div(cov.span_tri, faces, rounding_mode="floor")
    span_target = (frame * height + torch.div(cov.span_row, supersample, rounding_mode="floor")) * width
    return span_target.index_select(0, cov.sample_span) + torch.div(cov.col, supersample, rounding_mode="floor")


def sample_slots(targets: Tensor, position: Tensor, backend: str = "auto") -> Tensor:
    """``(S,)`` int64 slot of each cell of ``targets`` among the kept cells (``position`` of :func:`cell_slots`)."""
    check_backend(backend)
    if backend != "torch":
        fast = native.sample_slots(targets, position)
        if fast is not None:
            return fast
        native_missing(backend, "slot kernel", f"on {targets.device}")
    return position.index_select(0, targets).to(torch.int64) - 1


def cell_slots(targets: Tensor, keep: Tensor | None, num_cells: int,
               backend: str = "auto") -> tuple[Tensor, Tensor]:
    """The distinct cells of ``targets`` and ``keep``, and where each cell lies among them.

    Parameters
    ----------
    targets : Tensor
        ``(S,)`` int64 cells of the samples (any order, repeated).
    keep : Tensor | None
        ``(K,)`` int64 cells to keep even where no sample falls.
    num_cells : int
        ``N H W``: cells are below it.

    Returns
    -------
    tuple of Tensor
        ``cells`` ``(P,)`` int64, sorted; ``position`` ``(N H W,)`` int32, ``slot + 1`` at
        each kept cell (``cells[position[c] − 1] == c``), the count of kept cells up to
        ``c`` at any cell. ``backend`` as :func:`sample_cells`'s.
    """
    check_backend(backend)
    if backend != "torch":
        fast = native.mark_slots(targets, keep, num_cells)
        if fast is not None:
            return fast
        native_missing(backend, "slot kernel", f"on {targets.device}")
    mark = torch.zeros(num_cells, dtype=torch.int32, device=targets.device)
    mark.index_fill_(0, targets, 1)
    if keep is not None and keep.numel():
        mark.index_fill_(0, keep, 1)
    cells = torch.nonzero(mark).squeeze(1)
    return cells, torch.cumsum(mark, 0, dtype=torch.int32)
