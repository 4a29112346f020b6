"""ctypes binding of ``rasterize.c``: scan conversion into spans and samples.

:func:`rasterize_spans` returns the seven arrays of
:class:`~flexiclip.render.rasterize.Coverage`, bit-identical to the torch code's, or
``None`` where the kernel cannot run (not float32/float64 on the CPU, or no C compiler).
"""

from __future__ import annotations

import ctypes
from typing import Any

import torch
from torch import Tensor

from flexiclip.native.binding import ADDRESS, I64, bound, c_function, ptr

__all__ = ["overlapping_spans_samples", "rasterize_spans"]

#: a * b + c must round twice, as two torch ops do (the spans are compared bit for bit)
_FLAGS = ("-ffp-contract=off",)
#: Samples up to which the buffers are sized from the counts' upper bounds (one pass over the
#: rows); beyond (long thin triangles: a bound far above the count), the rows are counted first.
MAX_BOUND_SAMPLES = 1 << 24


def _bind(lib: ctypes.CDLL, _real: Any) -> ctypes.CDLL:
    c_function(lib, "rasterize_count", [I64] * 4 + [ADDRESS] * 4)
    c_function(lib, "rasterize_bound", [I64] * 4 + [ADDRESS] * 2)
    c_function(lib, "rasterize_fill", [I64] * 4 + [ADDRESS] * 3 + [I64] * 4 + [ADDRESS] * 8, restype=I64)
    c_function(lib, "overlapping_fill", [I64] * 2 + [ADDRESS] * 6, restype=I64)
    return lib


def rasterize_spans(corners: Tensor, edge_p: Tensor, edge_q: Tensor, height: int,
                    width: int) -> tuple[Tensor, ...] | None:
    """``(span_tri, span_row, span_c0, span_len, span_start, sample_span, col)``, all int64.

    Parameters
    ----------
    corners : Tensor
        ``(T, 3, 2)`` triangle corners in sample pixels.
    edge_p, edge_q : Tensor
        ``(T, 3)`` int64 start / end corner of each edge.
    height, width : int
        Raster size in sample pixels.

    Returns
    -------
    tuple of Tensor or None
        As :func:`~flexiclip.render.rasterize.rasterize_triangles`'s ``Coverage`` fields;
        ``None`` where the kernel cannot run.
    """
    lib = bound("rasterize", corners.dtype, corners.device, _bind, _FLAGS)
    if lib is None:
        return None
    c = corners.detach().contiguous()
    ep, eq = edge_p.to(torch.int64).contiguous(), edge_q.to(torch.int64).contiguous()
    num = int(c.shape[0])
    counts = torch.zeros(2, dtype=torch.int64)

    def fill() -> list[Tensor] | None:
        """The seven arrays in buffers of the sizes in ``counts`` (then the sizes written), or ``None``."""
        span_cap, sample_cap = (int(v) for v in counts)
        out = [torch.empty(span_cap, dtype=torch.int64) for _ in range(5)] + [
            torch.empty(sample_cap, dtype=torch.int64) for _ in range(2)]
        ok = lib.rasterize_fill(height, width, 0, num, ptr(c), ptr(ep), ptr(eq), 0, 0, span_cap, sample_cap,
                                *(ptr(t) for t in out), ptr(counts)) == 0
        return out if ok else None

    # sized from the counts' upper bounds, the rows are walked once (their count took 40 % as
    # long as the fill); where the bound is far too large, or was passed, counted exactly
    lib.rasterize_bound(height, width, 0, num, ptr(c), ptr(counts))
    out = fill() if int(counts[1]) <= MAX_BOUND_SAMPLES else None
    if out is None:
        lib.rasterize_count(height, width, 0, num, ptr(c), ptr(ep), ptr(eq), ptr(counts))
        out = fill()
        assert out is not None  # (exact capacities)
    spans, samples = (int(v) for v in counts)
    return tuple(t[:spans] for t in out[:5]) + tuple(t[:samples] for t in out[5:])


def overlapping_spans_samples(line: Tensor, span_c0: Tensor, span_len: Tensor, span_start: Tensor,
                              num_samples: int) -> Tensor | None:
    """``(K,)`` int64 samples whose pixel another span of the same line covers too, ascending.

    ``line`` ``(R,)`` is each span's raster line (spans of different lines never overlap);
    the other arrays are :class:`~flexiclip.render.rasterize.Coverage`'s. Exact: every such
    sample and no other. ``None`` where the kernel cannot run.
    """
    lib = bound("rasterize", torch.float32, line.device, _bind, _FLAGS)  # integer code: any build serves
    if lib is None:
        return None
    if line.numel() == 0:
        return torch.zeros(0, dtype=torch.int64)
    arrays = [t.to(torch.int64).contiguous() for t in (line, span_c0, span_len, span_start)]
    width = int((arrays[1] + arrays[2]).max())
    count = torch.zeros((int(arrays[0].max()) + 1) * width, dtype=torch.uint8)
    out = torch.empty(num_samples, dtype=torch.int64)
    n = lib.overlapping_fill(arrays[0].shape[0], width, *(ptr(t) for t in arrays), ptr(count), ptr(out))
    return out[:n].clone()
