"""render_pair_cells: the frames at the touched cells equal the dense frames, which are background elsewhere."""

from __future__ import annotations

import torch

from flexiclip.render.cell_frames import cell_slots
from flexiclip.train.components import build_components

from tests._support.cell_frames import scatter_to_frames
from tests._support.runs import KEYFRAMES, tiny_config


def _posed(tmp_path, dtype=torch.float32):
    cfg = tiny_config(tmp_path / "run", size=64, frames=5, face_area=0.0025, prompt="a boy waves",
                      guidance="keyframes", keyframes=KEYFRAMES)
    comps = build_components(cfg)
    with torch.no_grad():
        out = comps.motion()
    # the spatial pose moved a little: the flow loss's X_{J^P} is rendered on X_J's coverage
    return comps.renderer.to(dtype), out.vertices.to(dtype), (out.vertices_spatial + 0.3).to(dtype)


def test_cell_slots_are_the_sorted_distinct_cells_and_each_targets_position() -> None:
    targets = torch.tensor([7, 3, 7, 9, 3, 0])
    cells, position = cell_slots(targets, torch.tensor([5, 9]), 12)
    assert cells.tolist() == [0, 3, 5, 7, 9]
    slots = position.index_select(0, targets).long() - 1
    assert torch.equal(cells[slots], targets)


def test_cells_equal_the_dense_frames_and_the_rest_is_background(tmp_path) -> None:
    renderer, vertices, spatial = _posed(tmp_path)
    dense, dense_ref = renderer.render_pair(vertices, spatial)
    keep = torch.tensor([0, 3 * 64 * 64 + 5])  # a corner of frame 0 and a pixel of frame 3, untouched
    frames, ref = renderer.render_pair_cells(vertices, spatial, keep)
    assert ref is not None
    assert set(keep.tolist()) <= set(frames.cells.tolist())
    assert frames.cells.numel() < 0.6 * 5 * 64 * 64  # Pip leaves most of the canvas empty
    rgb, alpha = scatter_to_frames(frames, renderer.background)
    ref_rgb, _ = scatter_to_frames(ref, renderer.background)
    assert torch.equal(rgb, dense.rgb.detach())
    assert torch.equal(alpha, dense.alpha.detach())
    assert torch.equal(ref_rgb, dense_ref.rgb)
    # outside the cells the dense frames are exactly the background
    outside = torch.ones(5 * 64 * 64, dtype=torch.bool)
    outside[frames.cells] = False
    flat = dense.rgb.detach().transpose(0, 1).reshape(3, -1)[:, outside]
    assert torch.equal(flat, renderer.background.view(3, 1).expand_as(flat))


def test_gradients_of_the_cells_equal_the_dense_gradients_float64(tmp_path) -> None:
    renderer, vertices, spatial = _posed(tmp_path, torch.float64)
    vertices.requires_grad_(True)
    weights = torch.rand(5, 3, 64, 64, dtype=torch.float64, generator=torch.Generator().manual_seed(1))
    dense, _ = renderer.render_pair(vertices, spatial)
    (grad_dense,) = torch.autograd.grad((dense.rgb * weights).sum() + dense.alpha.sum(), vertices)
    frames, _ = renderer.render_pair_cells(vertices, None, torch.zeros(0, dtype=torch.int64))
    at_cells = weights.transpose(0, 1).reshape(3, -1)[:, frames.cells]
    (grad_cells,) = torch.autograd.grad((frames.rgb * at_cells).sum() + frames.alpha.sum(), vertices)
    assert grad_dense.abs().max() > 0
    torch.testing.assert_close(grad_cells, grad_dense, rtol=1e-10, atol=1e-10)
