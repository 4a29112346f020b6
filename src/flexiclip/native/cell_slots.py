"""ctypes binding of ``cell_slots.c``: the samples' output cells and their slots among the touched cells.

Each function returns what the torch code of :mod:`flexiclip.render.cell_frames` returns,
identically (integer work), or ``None`` where the kernel cannot run (not on the CPU, no C
compiler).
"""

from __future__ import annotations

import ctypes
from typing import Any

import torch
from torch import Tensor

from flexiclip.native.binding import ADDRESS, I64, bound, c_function, ptr

__all__ = ["mark_slots", "sample_cells", "sample_slots"]


def _bind(lib: ctypes.CDLL, _real: Any) -> ctypes.CDLL:
    c_function(lib, "sample_cells", [I64] * 5 + [ADDRESS] * 6)
    c_function(lib, "mark_slots", [I64, ADDRESS, I64, ADDRESS, I64, ADDRESS, ADDRESS], restype=I64)
    c_function(lib, "sample_slots", [I64, ADDRESS, ADDRESS, ADDRESS])
    return lib


def _lib(device: torch.device) -> ctypes.CDLL | None:
    return bound("cell_slots", torch.float32, device, _bind)  # integer code: one build serves every precision


def sample_cells(spans: tuple[Tensor, ...], num_samples: int, faces: int, height: int, width: int,
                 supersample: int) -> Tensor | None:
    """``(S,)`` int64 cell of each sample; ``spans`` = ``(span_tri, span_row, span_c0, span_len, span_start)``."""
    if (lib := _lib(spans[0].device)) is None:
        return None
    arrays = [t.to(torch.int64).contiguous() for t in spans]
    target = torch.empty(num_samples, dtype=torch.int64)
    lib.sample_cells(arrays[0].shape[0], faces, height, width, supersample, *(ptr(t) for t in arrays), ptr(target))
    return target


def mark_slots(targets: Tensor, keep: Tensor | None, num_cells: int) -> tuple[Tensor, Tensor] | None:
    """``(cells (P,) int64, position (num_cells,) int32)`` as :func:`~flexiclip.render.cell_frames.cell_slots`."""
    if (lib := _lib(targets.device)) is None:
        return None
    targets = targets.to(torch.int64).contiguous()
    keep = (torch.zeros(0, dtype=torch.int64) if keep is None else keep.to(torch.int64)).contiguous()
    position = torch.zeros(num_cells, dtype=torch.int32)
    cells = torch.empty(min(num_cells, targets.numel() + keep.numel()), dtype=torch.int64)
    count = lib.mark_slots(targets.numel(), ptr(targets), keep.numel(), ptr(keep), num_cells, ptr(position), ptr(cells))
    return cells[:count].clone(), position


def sample_slots(targets: Tensor, position: Tensor) -> Tensor | None:
    """``(S,)`` int64 ``position[targets] − 1``: each sample's slot."""
    if (lib := _lib(targets.device)) is None:
        return None
    targets, position = targets.to(torch.int64).contiguous(), position.to(torch.int32).contiguous()
    base = torch.empty(targets.numel(), dtype=torch.int64)
    lib.sample_slots(targets.numel(), ptr(targets), ptr(position), ptr(base))
    return base
