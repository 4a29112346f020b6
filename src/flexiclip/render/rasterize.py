"""Watertight, vectorised scan conversion of triangles (no gradients).

Every triangle of every frame is cut into pixel rows; each row's covered span
is the interval between the triangle's edge crossings at the row centre. The
spans are then expanded into one ``(triangle, pixel)`` coverage sample per
covered pixel centre (:func:`segment_ids`); there is no Python loop over
pixels or faces.

Watertightness: an edge shared by two faces is always evaluated from its
lower-index vertex to its higher-index one, so both faces compute bit-identical
crossings and bounds are inclusive on both sides. A pixel centre on a shared
edge is therefore covered by both faces (resolved later by priority), never by
neither.

Coordinates are *sample* pixels: pixel ``(r, c)`` of the raster has its centre
at ``(c + 0.5, r + 0.5)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from flexiclip.native.rasterize import overlapping_spans_samples, rasterize_spans
from flexiclip.native.binding import check_backend, native_missing

#: Corner pairs of a triangle's three edges (a→b, b→c, c→a).
_EDGE_CORNERS = ((0, 1), (1, 2), (2, 0))


def segment_ids(counts: Tensor, total: int | None = None) -> Tensor:
    """``(S,)`` int64: index ``i`` repeated ``counts[i]`` times (``S = counts.sum()``).

    Same result as ``torch.repeat_interleave(torch.arange(len(counts)), counts)``;
    built from a scatter and cumulative sums, which on CPU avoids
    ``repeat_interleave``'s per-call thread start-up (milliseconds on a busy
    machine, for any size).
    """
    total = int(counts.sum()) if total is None else total
    marks = torch.zeros(total + 1, dtype=torch.int64, device=counts.device)
    marks.index_add_(0, torch.cumsum(counts, 0), torch.ones_like(counts))
    return torch.cumsum(marks[:-1], 0)


@dataclass
class Coverage:
    """Pixel centres covered by triangles, as row spans and one sample per pixel.

    A *span* is the run of covered pixel centres of one triangle on one pixel
    row; its samples are contiguous and ordered by column. Spans are ordered
    by triangle, then row.

    Attributes
    ----------
    span_tri : Tensor
        ``(R,)`` int64 triangle of each span (index into the batch given to
        :func:`rasterize_triangles`).
    span_row : Tensor
        ``(R,)`` int64 pixel row of each span.
    span_c0 : Tensor
        ``(R,)`` int64 first column of each span.
    span_len : Tensor
        ``(R,)`` int64 number of samples of each span (at least 1).
    span_start : Tensor
        ``(R,)`` int64 index of the span's first sample.
    sample_span : Tensor
        ``(S,)`` int64 span of each sample.
    col : Tensor
        ``(S,)`` int64 pixel column of each sample.
    """

    span_tri: Tensor
    span_row: Tensor
    span_c0: Tensor
    span_len: Tensor
    span_start: Tensor
    sample_span: Tensor
    col: Tensor

    @property
    def num_samples(self) -> int:
        return int(self.col.shape[0])


def canonical_edge_corners(faces: Tensor) -> tuple[Tensor, Tensor]:
    """For each face edge, the corner holding its lower- and higher-index vertex.

    Parameters
    ----------
    faces : Tensor
        ``(F, 3)`` int64 vertex indices.

    Returns
    -------
    tuple of Tensor
        ``(p, q)``, each ``(F, 3)`` int64 corner indices in ``{0, 1, 2}``: edge
        ``e`` of face ``f`` runs from corner ``p[f, e]`` to corner ``q[f, e]``
        with ``faces[f, p] < faces[f, q]``.
    """
    a = torch.tensor([e[0] for e in _EDGE_CORNERS], device=faces.device)
    b = torch.tensor([e[1] for e in _EDGE_CORNERS], device=faces.device)
    va, vb = faces[:, a], faces[:, b]
    swap = va > vb
    p = torch.where(swap, b.expand_as(va), a.expand_as(va))
    q = torch.where(swap, a.expand_as(va), b.expand_as(va))
    return p, q


@torch.no_grad()
def rasterize_triangles(
    corners: Tensor,
    edge_p: Tensor,
    edge_q: Tensor,
    height: int,
    width: int,
    backend: str = "auto",
) -> Coverage:
    """Enumerate the pixel centres inside each triangle.

    Parameters
    ----------
    corners : Tensor
        ``(T, 3, 2)`` float triangle corners in sample pixels (any orientation;
        inverted and degenerate triangles are fine).
    edge_p, edge_q : Tensor
        ``(T, 3)`` int64 start / end corner of each edge, from
        :func:`canonical_edge_corners` (repeated per frame).
    height, width : int
        Raster size in sample pixels; samples outside it are dropped.
    backend : str
        ``auto`` (default): the C kernel (:mod:`flexiclip.native.rasterize`) where it runs,
        else torch; ``native``: the kernel or ``RuntimeError``; ``torch``: the torch code.
        Both give bit-identical coverage.

    Returns
    -------
    Coverage
        One sample per covered pixel centre and triangle.
    """
    check_backend(backend)
    if backend != "torch":
        spans = rasterize_spans(corners, edge_p, edge_q, height, width)
        if spans is not None:
            return Coverage(*spans)
        native_missing(backend, "rasteriser", f"{corners.dtype} on {corners.device}")
    device = corners.device
    c = corners.detach()
    finite = torch.isfinite(c).flatten(1).all(dim=1)
    c = torch.where(finite[:, None, None], c, torch.zeros_like(c))  # non-finite triangles cover nothing
    ys = c[..., 1]
    r0 = torch.ceil(ys.amin(dim=1) - 0.5).clamp_(min=0)
    r1 = torch.floor(ys.amax(dim=1) - 0.5).clamp_(max=height - 1)
    nrows = (r1 - r0 + 1).clamp_(min=0).to(torch.int64)
    # Cull triangles whose x-extent misses the raster.
    xs = c[..., 0]
    off = (xs.amax(dim=1) < 0.5) | (xs.amin(dim=1) > width - 0.5) | ~finite
    nrows = torch.where(off, torch.zeros_like(nrows), nrows)
    row_tri = segment_ids(nrows)
    start = torch.cumsum(nrows, 0) - nrows
    row = r0.to(torch.int64).index_select(0, row_tri) + (
        torch.arange(row_tri.shape[0], device=device) - start.index_select(0, row_tri)
    )
    y = (row.to(c.dtype) + 0.5)[:, None]  # (R, 1)

    flat_c = c.reshape(-1, 2)
    base = 3 * row_tri[:, None]
    p = flat_c.index_select(0, (base + edge_p.index_select(0, row_tri)).flatten()).view(-1, 3, 2)  # (R, 3, 2)
    q = flat_c.index_select(0, (base + edge_q.index_select(0, row_tri)).flatten()).view(-1, 3, 2)
    px, py, qx, qy = p[..., 0], p[..., 1], q[..., 0], q[..., 1]
    dy = qy - py
    flat = dy == 0
    t = (y - py) / torch.where(flat, torch.ones_like(dy), dy)
    x = px + t * (qx - px)
    x = torch.where(y == py, px, torch.where(y == qy, qx, x))
    lo_y, hi_y = torch.minimum(py, qy), torch.maximum(py, qy)
    cross = (~flat) & (y >= lo_y) & (y <= hi_y)
    horiz = flat & (y == py)
    inf = torch.full_like(x, float("inf"))
    xlo = torch.where(cross, x, torch.where(horiz, torch.minimum(px, qx), inf)).amin(dim=1)
    xhi = torch.where(cross, x, torch.where(horiz, torch.maximum(px, qx), -inf)).amax(dim=1)
    good = torch.isfinite(xlo) & torch.isfinite(xhi)
    c0 = torch.ceil(torch.where(good, xlo, torch.zeros_like(xlo)) - 0.5).clamp_(min=0)
    c1 = torch.floor(torch.where(good, xhi, -torch.ones_like(xhi)) - 0.5).clamp_(max=width - 1)
    ncol = (c1 - c0 + 1).clamp_(min=0).to(torch.int64)
    keep = torch.nonzero(ncol > 0).squeeze(1)
    ncol, c0i = ncol.index_select(0, keep), c0.to(torch.int64).index_select(0, keep)
    total = int(ncol.sum())
    sample_span = segment_ids(ncol, total)
    start = torch.cumsum(ncol, 0) - ncol
    col = torch.arange(total, device=device) + (c0i - start).index_select(0, sample_span)
    return Coverage(row_tri.index_select(0, keep), row.index_select(0, keep), c0i, ncol, start, sample_span, col)


@torch.no_grad()
def overlapping_samples(cov: Coverage, line: Tensor, backend: str = "auto") -> Tensor:
    """Samples whose pixel is also covered by another span of the same line.

    The C kernel (:mod:`flexiclip.native.rasterize`, ``backend`` ``auto`` or ``native``)
    counts each pixel's spans and returns exactly these samples. The torch code
    (``backend="torch"``, or no kernel) works on spans only (a sort of the spans, no
    per-sample pass); it may return a few extra samples near overlaps, never miss one.
    The renderer draws an extra sample as it would otherwise (alone at its pixel, the
    front-to-back composite gives it its full weight), so both give the same frames.

    Parameters
    ----------
    cov : Coverage
        Output of :func:`rasterize_triangles`.
    line : Tensor
        ``(R,)`` int64 key of each span's raster line (e.g. ``frame * H + row``);
        spans with different keys never overlap.

    Returns
    -------
    Tensor
        ``(K,)`` int64 sample indices, ascending and unique.
    """
    check_backend(backend)
    if backend != "torch":
        exact = overlapping_spans_samples(line, cov.span_c0, cov.span_len, cov.span_start, cov.num_samples)
        if exact is not None:
            return exact
        native_missing(backend, "overlap count", f"on {line.device}")
    device = line.device
    R = line.shape[0]
    if R == 0:
        return torch.zeros(0, dtype=torch.int64, device=device)
    c0, c1 = cov.span_c0, cov.span_c0 + cov.span_len - 1
    width = int(c1.max()) + 2
    order = torch.argsort(line * width + c0)
    ln, a, b = (t.index_select(0, order) for t in (line, c0, c1))
    same_prev = torch.zeros(R, dtype=torch.bool, device=device)
    same_prev[1:] = ln[1:] == ln[:-1]
    # Running max of span ends within each line (lines sorted, so offset by line).
    run = torch.cummax(ln * width + b, dim=0).values - ln * width
    prev_max = torch.full_like(b, -1)
    prev_max[1:] = torch.where(same_prev[1:], run[:-1], torch.full_like(b[1:], -1))
    next_start = torch.full_like(a, width)
    next_start[:-1] = torch.where(same_prev[1:], a[1:], torch.full_like(a[:-1], width))
    left_hi = torch.minimum(prev_max, b)  # columns a..left_hi overlap earlier spans
    right_lo = torch.maximum(next_start, a)  # columns right_lo..b overlap later spans
    has_left, has_right = left_hi >= a, right_lo <= b
    merged = has_left & has_right & (left_hi + 1 >= right_lo)
    # Up to two column intervals per span: [a, left_hi] and [right_lo, b] (or one merged).
    lo1 = a
    hi1 = torch.where(merged, b, left_hi)
    ok1 = has_left | merged
    lo2 = right_lo
    hi2 = b
    ok2 = has_right & ~merged
    first = cov.span_start.index_select(0, order) - a  # sample index of column c is first + c
    i1, i2 = torch.nonzero(ok1).squeeze(1), torch.nonzero(ok2).squeeze(1)
    lo = torch.cat([lo1.index_select(0, i1), lo2.index_select(0, i2)])
    n = torch.cat([(hi1 - lo1 + 1).index_select(0, i1), (hi2 - lo2 + 1).index_select(0, i2)])
    off = torch.cat([first.index_select(0, i1), first.index_select(0, i2)]) + lo
    total = int(n.sum()) if n.numel() else 0
    if total == 0:
        return torch.zeros(0, dtype=torch.int64, device=device)
    which = segment_ids(n, total)
    within = torch.arange(total, device=device) - (torch.cumsum(n, 0) - n).index_select(0, which)
    cells: Tensor = torch.unique(off.index_select(0, which) + within)
    return cells
