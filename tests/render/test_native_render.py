"""The renderer's C kernels against its torch code: the rasteriser bit for bit, the shading to rounding."""

from __future__ import annotations

import ctypes

import pytest
import torch

from flexiclip.render.rasterize import Coverage, canonical_edge_corners, overlapping_samples, rasterize_triangles
from flexiclip.render.span_shading import shade_spans
from flexiclip.render.texture_atlas import build_atlas
from tests._support.native import require_kernel

DTYPES = (torch.float32, torch.float64)


def _triangles(count: int, dtype: torch.dtype, seed: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Random triangles over and beyond a 48×64 raster, with the cases scan conversion gets wrong:
    corners on pixel centres and rows, flat and degenerate triangles, NaN and inf corners."""
    g = torch.Generator().manual_seed(seed)
    corners = torch.rand(count, 3, 2, generator=g, dtype=dtype) * 80 - 10
    corners[: count // 5] = torch.round(corners[: count // 5] * 2) / 2  # on centres and edges
    corners[count // 5: count // 4, 1] = corners[count // 5: count // 4, 0]  # two equal corners
    corners[count // 4: count // 4 + 10, :, 1] = 20.5  # flat on a row centre
    corners[-6:-3, 0, 0] = float("nan")
    corners[-3:, 1, 1] = float("inf")
    faces = torch.randint(0, 4 * count, (count, 3), generator=g)
    edge_p, edge_q = canonical_edge_corners(faces)
    return corners, edge_p, edge_q


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("seed", range(4))
def test_native_rasteriser_is_bit_identical(dtype: torch.dtype, seed: int) -> None:
    require_kernel("rasterize", "float64" if dtype == torch.float64 else "float32", ("-ffp-contract=off",))
    corners, edge_p, edge_q = _triangles(400, dtype, seed)
    ref = rasterize_triangles(corners, edge_p, edge_q, 64, 48, backend="torch")
    fast = rasterize_triangles(corners, edge_p, edge_q, 64, 48, backend="native")
    assert ref.num_samples > 1000
    for name in Coverage.__dataclass_fields__:
        a, b = getattr(ref, name), getattr(fast, name)
        assert a.dtype == b.dtype == torch.int64 and torch.equal(a, b), name


@pytest.mark.parametrize("dtype", DTYPES)
def test_the_count_bounds_hold_and_the_exact_paths_give_the_same_coverage(
        dtype: torch.dtype, monkeypatch: pytest.MonkeyPatch) -> None:
    """``rasterize_bound`` is never below the exact counts (thin, large, clipped, NaN triangles),
    and both ways round it (bound too large for the buffers; a bound that is passed) give the
    same coverage."""
    import flexiclip.native.rasterize as native

    require_kernel("rasterize", "float64" if dtype == torch.float64 else "float32", ("-ffp-contract=off",))
    corners, edge_p, edge_q = _triangles(400, dtype, 7)
    corners[:20, 2] = corners[:20, 0] + torch.tensor([300.0, 1.5], dtype=dtype)  # long and thin, off the raster
    lib = native.bound("rasterize", dtype, corners.device, native._bind, native._FLAGS)
    assert lib is not None
    c = corners.contiguous()
    ep, eq = edge_p.contiguous(), edge_q.contiguous()
    bounds, exact = torch.zeros(2, dtype=torch.int64), torch.zeros(2, dtype=torch.int64)
    for t0, t1 in ((0, 400), (0, 20), (20, 400), (390, 400)):
        lib.rasterize_bound(64, 48, t0, t1, native.ptr(c), native.ptr(bounds))
        lib.rasterize_count(64, 48, t0, t1, native.ptr(c), native.ptr(ep), native.ptr(eq), native.ptr(exact))
        assert bool((bounds >= exact).all()) and int(exact[1]) > 0, (t0, t1, bounds, exact)
    ref = rasterize_triangles(corners, edge_p, edge_q, 64, 48, backend="torch")

    def check() -> None:
        fast = rasterize_triangles(corners, edge_p, edge_q, 64, 48, backend="native")
        for name in Coverage.__dataclass_fields__:
            assert torch.equal(getattr(ref, name), getattr(fast, name)), name

    check()
    monkeypatch.setattr(native, "MAX_BOUND_SAMPLES", 0)  # counted exactly first
    check()
    monkeypatch.undo()

    class TooSmallBound:  # a bound that the fill passes: counted exactly, then filled again
        def __getattr__(self, name: str) -> object:
            return getattr(lib, name)

        def rasterize_bound(self, *args: object) -> None:
            lib.rasterize_bound(*args)
            address = args[-1]
            assert isinstance(address, ctypes.c_void_p) and address.value is not None
            written = (ctypes.c_int64 * 2).from_address(address.value)
            written[0], written[1] = 3, 5

    monkeypatch.setattr(native, "bound", lambda *args: TooSmallBound())
    check()


def test_native_rasteriser_on_a_shared_edge_mesh() -> None:
    """A grid of triangles sharing edges: each pixel centre inside is covered (watertight), as in torch."""
    require_kernel("rasterize", "float32", ("-ffp-contract=off",))
    ys, xs = torch.meshgrid(torch.linspace(3.2, 40.7, 9), torch.linspace(2.1, 30.9, 7), indexing="ij")
    points = torch.stack([xs, ys], -1).reshape(-1, 2) + 0.3 * torch.sin(torch.arange(63.0))[:, None]
    quads = [(r * 7 + c, r * 7 + c + 1, (r + 1) * 7 + c, (r + 1) * 7 + c + 1) for r in range(8) for c in range(6)]
    faces = torch.tensor([f for a, b, c, d in quads for f in ((a, b, c), (b, d, c))])
    edge_p, edge_q = canonical_edge_corners(faces)
    corners = points[faces]
    fast = rasterize_triangles(corners, edge_p, edge_q, 48, 36, backend="native")
    ref = rasterize_triangles(corners, edge_p, edge_q, 48, 36, backend="torch")
    assert torch.equal(fast.col, ref.col) and torch.equal(fast.sample_span, ref.sample_span)
    rows = fast.span_row.index_select(0, fast.sample_span)
    covered = torch.zeros(48, 36, dtype=torch.int64)
    covered.index_put_((rows, fast.col), torch.ones_like(rows), accumulate=True)
    inner = covered[8:38, 6:28]  # well inside the grid's outline
    assert inner.min() >= 1


def _scene(dtype: torch.dtype, seed: int = 0) -> tuple[torch.Tensor, Coverage, torch.Tensor, torch.Tensor]:
    """Random maps of 60 triangles into a random 2-layer atlas, their coverage, and the samples' indices."""
    g = torch.Generator().manual_seed(seed)
    corners, edge_p, edge_q = _triangles(60, dtype, seed)
    corners = torch.nan_to_num(corners, nan=3.0, posinf=7.0)
    cov = rasterize_triangles(corners, edge_p, edge_q, 40, 40, backend="torch")
    grid = (torch.randn(6, 60, generator=g, dtype=dtype) * torch.tensor([0.04, 0.04, 0.6] * 2, dtype=dtype)[:, None])
    atlas = build_atlas(torch.rand(2, 4, 12, 16, generator=g, dtype=dtype))
    return grid, cov, atlas, torch.arange(cov.num_samples)


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("layout", ["cells", "dense"])
def test_native_shading_matches_torch(dtype: torch.dtype, layout: str) -> None:
    """Forward values and the maps' gradient equal torch's (``grid_sample`` + ``index_add``), with
    samples left out (negative base) contributing nothing, in both buffer layouts."""
    require_kernel("shade", "float64" if dtype == torch.float64 else "float32")
    grid, cov, atlas, order = _scene(dtype)
    samples = cov.num_samples
    cells = 1 + samples // 3
    base = order % cells if layout == "cells" else (order * 7) % 500  # shared cells, as supersampling makes
    stride, length = (cells, 4 * cells) if layout == "cells" else (500, 2000)
    base[::11] = -1
    results = {}
    for backend in ("torch", "native"):
        g = grid.clone().requires_grad_(True)
        out = shade_spans(g, cov, base, stride, atlas, k=1.3, ss=2, length=length, backend=backend)
        weights = torch.linspace(-1, 2, length, dtype=dtype)
        assert out.shape == (length,)
        (out * weights).sum().backward()
        results[backend] = (out.detach(), g.grad)
    (ref, ref_grad), (fast, fast_grad) = results["torch"], results["native"]
    tol = 1e-12 if dtype == torch.float64 else 1e-5
    assert ref.abs().max() > 0.1 and ref_grad.abs().max() > 0.1
    torch.testing.assert_close(fast, ref, rtol=tol, atol=tol)
    torch.testing.assert_close(fast_grad, ref_grad, rtol=tol * 10, atol=tol * 10 * float(ref_grad.abs().max()))
    assert (base >= 0).any() and (base < 0).any()
    if layout == "cells":  # a cell only left-out samples reach stays zero
        hit = torch.zeros(cells, dtype=torch.bool)
        hit[base[base >= 0]] = True
        assert torch.equal(fast[:cells][~hit], torch.zeros_like(fast[:cells][~hit]))


def test_native_shading_gradcheck() -> None:
    """The hand-written backward against finite differences (float64)."""
    require_kernel("shade", "float64")
    grid, cov, atlas, order = _scene(torch.float64, seed=2)
    base = order % 97
    g = grid.clone().requires_grad_(True)

    def run(maps: torch.Tensor) -> torch.Tensor:
        return shade_spans(maps, cov, base, 97, atlas, k=1.3, ss=2, length=4 * 97, backend="native")

    assert torch.autograd.gradcheck(run, (g,), eps=1e-7, atol=1e-6, rtol=1e-5)


def test_native_overlaps_are_exactly_the_multiply_covered_pixels() -> None:
    """The C count returns every sample whose pixel another span of its line covers, and no other;
    the torch code's set (a span-interval bound) contains it."""
    require_kernel("rasterize", "float32", ("-ffp-contract=off",))
    corners, edge_p, edge_q = _triangles(300, torch.float32, seed=7)
    cov = rasterize_triangles(corners, edge_p, edge_q, 64, 48, backend="torch")
    frame = torch.arange(cov.span_tri.numel()) % 3  # three "frames" of the same raster: lines never mix
    line = frame * 64 + cov.span_row
    pixel = (line.index_select(0, cov.sample_span)) * 48 + cov.col
    counts = torch.bincount(pixel, minlength=int(pixel.max()) + 1)
    expected = torch.nonzero(counts.index_select(0, pixel) >= 2).squeeze(1)
    exact = overlapping_samples(cov, line, backend="native")
    bound = overlapping_samples(cov, line, backend="torch")
    assert expected.numel() > 100 and torch.equal(exact, expected)
    assert bool(torch.isin(exact, bound).all()) and bound.numel() >= exact.numel()


@pytest.mark.parametrize("with_keep", [True, False])
def test_native_cells_and_slots_equal_torch(with_keep: bool) -> None:
    """Each sample's cell, the kept cells, their positions and each sample's slot: the same
    integers from the C kernel as from torch (three frames of a supersampled raster)."""
    require_kernel("cell_slots", "float32")
    from flexiclip.render.cell_frames import cell_slots, sample_cells, sample_slots

    corners, edge_p, edge_q = _triangles(300, torch.float32, seed=11)
    cov = rasterize_triangles(corners, edge_p, edge_q, 64, 48, backend="torch")
    faces, height, width, ss = 100, 32, 24, 2  # 300 triangles = 3 frames of 100 faces
    num_cells = 3 * height * width
    keep = torch.randint(0, num_cells, (50,), generator=torch.Generator().manual_seed(3)) if with_keep else None
    results = {}
    for backend in ("torch", "native"):
        target = sample_cells(cov, faces, height, width, ss, backend=backend)
        cells, position = cell_slots(target, keep, num_cells, backend=backend)
        results[backend] = (target, cells, position, sample_slots(target, position, backend=backend))
    for a, b in zip(results["torch"], results["native"]):
        assert a.dtype == b.dtype and torch.equal(a, b)
    target, cells, _, slots = results["native"]
    assert target.numel() > 1000 and torch.equal(cells.index_select(0, slots), target)  # cells[slot] is the cell
    if keep is not None:
        assert bool(torch.isin(keep, cells).all())
