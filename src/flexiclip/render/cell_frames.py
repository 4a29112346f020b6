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

__all__ = ["CellFrames", "cell_slots"]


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


def cell_slots(targets: Tensor, keep: Tensor | None, num_cells: int) -> tuple[Tensor, Tensor]:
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
        each kept cell (``cells[position[c] − 1] == c``).
    """
    mark = torch.zeros(num_cells, dtype=torch.int32, device=targets.device)
    mark.index_fill_(0, targets, 1)
    if keep is not None and keep.numel():
        mark.index_fill_(0, keep, 1)
    cells = torch.nonzero(mark).squeeze(1)
    return cells, torch.cumsum(mark, 0, dtype=torch.int32)
