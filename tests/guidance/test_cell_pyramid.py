"""The target prior on cells equals the target prior on the dense frames: losses, logs and gradients."""

from __future__ import annotations

import pytest
import torch

from flexiclip.guidance.cell_pyramid import cell_pyramid_sums, window_counts
from flexiclip.guidance.pyramid_sums import pyramid_sums
from flexiclip.guidance.target import TargetConfig, TargetGuidance
from flexiclip.render.cell_frames import CellFrames
from tests._support.native import require_kernel


def _sparse_video(n: int, height: int, width: int, gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """A ``(n, 3, H, W)`` float64 video that is white except at random pixels, and those cells."""
    video = torch.ones(n, 3, height, width, dtype=torch.float64)
    touched = torch.rand(n, height, width, generator=gen) < 0.2
    colours = torch.rand(n, 3, height, width, generator=gen, dtype=torch.float64)
    video = torch.where(touched[:, None], colours, video)
    return video, torch.nonzero(touched.flatten()).squeeze(1)


def _on_cells(video: torch.Tensor, cells: torch.Tensor) -> CellFrames:
    rgb = video.transpose(0, 1).reshape(3, -1)[:, cells]
    return CellFrames(cells, rgb, torch.ones(1, cells.numel(), dtype=video.dtype), tuple(video.shape))


def test_window_counts_are_the_ceil_mode_boxes() -> None:
    assert window_counts(10, 4, torch.device("cpu")).tolist() == [4, 4, 2]
    assert window_counts(8, 4, torch.device("cpu")).tolist() == [4, 4]


@pytest.mark.parametrize("backend", ["torch", "native"])
@pytest.mark.parametrize("shape", [(2, 32, 32), (3, 37, 29)])
def test_sums_on_cells_equal_the_dense_sums_and_gradients(shape: tuple[int, int, int], backend: str) -> None:
    if backend == "native":
        require_kernel("box_average", "float64")
    gen = torch.Generator().manual_seed(2)
    video, cells = _sparse_video(*shape, gen)
    target, target_cells = _sparse_video(*shape, gen)
    reference, _ = _sparse_video(*shape, gen)
    union = torch.unique(torch.cat([cells, target_cells]))
    # the reference is only compared where the render is: background elsewhere, like the render
    outside = torch.ones(video[:, 0].numel(), dtype=torch.bool)
    outside[union] = False
    reference = torch.where(outside.view(video.shape[0], 1, *video.shape[2:]), 1.0, reference)
    factors = (1, 4, 16)
    dense = video.clone().requires_grad_(True)
    sums, flow = pyramid_sums(dense, target, factors, reference)
    (grad,) = torch.autograd.grad(sums.sum() * 0.3 + flow, dense)
    frames = _on_cells(video, union)
    frames.rgb.requires_grad_(True)
    ref_frames = _on_cells(reference, union)
    cell_sums, cell_flow = cell_pyramid_sums(frames, target.transpose(0, 1).reshape(3, -1), factors, ref_frames,
                                             backend=backend)
    (cell_grad,) = torch.autograd.grad(cell_sums.sum() * 0.3 + cell_flow, frames.rgb)
    torch.testing.assert_close(cell_sums.detach(), sums.detach(), rtol=1e-12, atol=1e-10)
    torch.testing.assert_close(cell_flow.detach(), flow.detach(), rtol=1e-12, atol=1e-10)
    torch.testing.assert_close(cell_grad, grad.transpose(0, 1).reshape(3, -1)[:, union], rtol=1e-12, atol=1e-12)


def _cells_case(dtype: torch.dtype, seed: int = 5) -> tuple[CellFrames, torch.Tensor, CellFrames]:
    gen = torch.Generator().manual_seed(seed)
    video, cells = _sparse_video(3, 37, 29, gen)
    target, target_cells = _sparse_video(3, 37, 29, gen)
    reference, _ = _sparse_video(3, 37, 29, gen)
    union = torch.unique(torch.cat([cells, target_cells]))
    frames, ref = _on_cells(video.to(dtype), union), _on_cells(reference.to(dtype), union)
    return frames, target.to(dtype).transpose(0, 1).reshape(3, -1), ref


@pytest.mark.parametrize("factors", [(1, 4, 16), (1,), (4, 16), (16, 1, 4, 2)])
@pytest.mark.parametrize("with_reference", [True, False])
def test_fused_walk_equals_the_torch_passes_in_float32(factors: tuple[int, ...], with_reference: bool) -> None:
    """The C walk (float64 sums) and the torch passes agree, values and gradients, whatever levels are
    asked, in any order, with and without the flow term."""
    require_kernel("box_average", "float32")
    frames, target, ref = _cells_case(torch.float32)
    results = []
    for backend in ("native", "torch"):
        rgb = frames.rgb.clone().requires_grad_(True)
        f = CellFrames(frames.cells, rgb, frames.alpha, frames.shape)
        sums, flow = cell_pyramid_sums(f, target, factors, ref if with_reference else None, backend=backend)
        weights = torch.linspace(0.5, 1.5, len(factors))
        (grad,) = torch.autograd.grad((sums * weights).sum() + 0.7 * flow, rgb)
        results.append((sums.detach(), flow.detach(), grad))
    for fused, passes in zip(*results):
        torch.testing.assert_close(fused, passes, rtol=2e-5, atol=1e-6)
    if not with_reference:
        assert float(results[0][1]) == 0.0


def test_fused_walk_gradcheck_and_an_unused_level() -> None:
    require_kernel("box_average", "float64")
    frames, target, ref = _cells_case(torch.float64, seed=6)
    keep = torch.arange(0, frames.cells.numel(), 7)  # a few cells: gradcheck stays quick
    rgb = frames.rgb[:, keep].clone().requires_grad_(True)
    cells, tgt, ref_rgb = frames.cells[keep], target, ref.rgb[:, keep]

    def sums(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        f = CellFrames(cells, x, frames.alpha[:, keep], frames.shape)
        return cell_pyramid_sums(f, tgt, (1, 4, 8), CellFrames(cells, ref_rgb, frames.alpha[:, keep], frames.shape),
                                 backend="native")

    assert torch.autograd.gradcheck(sums, (rgb,))
    # only the flow term used: the levels' gradients are absent (None) and count as zero
    (grad,) = torch.autograd.grad(sums(rgb)[1], rgb)
    torch.testing.assert_close(grad, 2 * (rgb - ref_rgb).detach(), rtol=1e-12, atol=1e-12)


def test_guidance_on_cells_gives_the_dense_losses_and_logs() -> None:
    gen = torch.Generator().manual_seed(4)
    video, cells = _sparse_video(4, 64, 64, gen)
    target, _ = _sparse_video(4, 64, 64, gen)
    guidance = TargetGuidance(target.float(), TargetConfig())
    keep = guidance.off_background(torch.ones(3))
    assert torch.equal(keep, torch.nonzero((target != 1).any(1).flatten()).squeeze(1))
    union = torch.unique(torch.cat([cells, keep]))
    dense = guidance(video.float(), reference=video.float(), generator=torch.Generator().manual_seed(9))
    cell = guidance.on_cells(_on_cells(video.float(), union), reference=_on_cells(video.float(), union),
                             generator=torch.Generator().manual_seed(9))
    assert dense.losses.keys() == cell.losses.keys() == {"sds", "flow_score"}
    for name in dense.losses:
        torch.testing.assert_close(cell.losses[name], dense.losses[name], rtol=1e-5, atol=1e-9)
    assert cell.logs.keys() == dense.logs.keys()
    for name in dense.logs:
        assert cell.logs[name] == pytest.approx(dense.logs[name], rel=1e-5, abs=1e-9)


def test_frames_of_another_size_than_the_target_are_an_input_error() -> None:
    guidance = TargetGuidance(torch.ones(2, 3, 16, 16))
    frames = CellFrames(torch.zeros(1, dtype=torch.int64), torch.ones(3, 1), torch.ones(1, 1), (3, 3, 16, 16))
    with pytest.raises(Exception, match="same --frames and --size"):
        guidance.on_cells(frames)


@pytest.mark.parametrize("backend", ["torch", "native"])
@pytest.mark.parametrize("order", ["sorted", "shuffled"])
def test_box_average_is_the_dense_ceil_mode_pool(backend: str, order: str) -> None:
    """Both backends equal ``avg_pool2d(ceil_mode=True)`` of the dense video (edge boxes of 37 × 29
    at factor 4 are partial), cells in order or not; the C walk's fallback handles the latter."""
    from flexiclip.guidance.cell_pyramid import box_average
    from tests._support.native import require_kernel

    if backend == "native":
        require_kernel("box_average", "float64")
    gen = torch.Generator().manual_seed(4)
    video, cells = _sparse_video(3, 37, 29, gen)
    values = (video.transpose(0, 1).reshape(3, -1)[:, cells] - 1.0).requires_grad_(True)  # zero elsewhere
    if order == "shuffled":
        perm = torch.randperm(cells.numel(), generator=gen)
        cells, values = cells[perm], values.detach()[:, perm].requires_grad_(True)
    coarse = box_average(values, cells, 3, 37, 29, 4, backend=backend)
    dense = (video - 1.0).requires_grad_(True)
    pooled = torch.nn.functional.avg_pool2d(dense, 4, ceil_mode=True)  # (n, 3, 10, 8)
    torch.testing.assert_close(coarse.view(3, 3, 10, 8).transpose(0, 1), pooled, rtol=1e-12, atol=1e-12)
    weights = torch.randn(coarse.shape, generator=gen, dtype=torch.float64)
    (grad,) = torch.autograd.grad((coarse * weights).sum(), values)
    (dense_grad,) = torch.autograd.grad((pooled * weights.view(3, 3, 10, 8).transpose(0, 1)).sum(), dense)
    torch.testing.assert_close(grad, dense_grad.transpose(0, 1).reshape(3, -1)[:, cells], rtol=1e-12, atol=1e-12)


def test_a_target_that_is_not_the_whole_video_is_refused() -> None:
    frames, target, ref = _cells_case(torch.float32)
    with pytest.raises(ValueError, match="target must be the"):
        cell_pyramid_sums(frames, target.index_select(1, frames.cells), (1, 4), ref)


def test_a_cell_outside_the_video_is_refused_by_both_backends() -> None:
    frames, target, ref = _cells_case(torch.float32)
    for bad in (-1, target.shape[1]):
        cells = frames.cells.clone()
        cells[-1] = bad
        broken = CellFrames(cells, frames.rgb, frames.alpha, frames.shape)
        for backend in ("native", "torch"):
            if backend == "native":
                require_kernel("box_average", "float32")
            with pytest.raises((IndexError, RuntimeError)):  # torch's index_select raises a RuntimeError
                cell_pyramid_sums(broken, target, (1, 4), ref, backend=backend)


@pytest.mark.parametrize("bad", [-1, 3 * 37 * 29, 2**40])
def test_box_average_refuses_a_cell_outside_the_video(bad: int) -> None:
    from flexiclip.guidance.cell_pyramid import box_average

    require_kernel("box_average", "float64")
    cells = torch.tensor([0, 5, bad])
    with pytest.raises(IndexError):
        box_average(torch.ones(3, 3, dtype=torch.float64), cells, 3, 37, 29, 4, backend="native")
