"""canvas_fit: identity inside, the least shift, a shrink only when the clip is larger than the canvas."""

from __future__ import annotations

import numpy as np
import pytest

from flexiclip.render.canvas_fit import canvas_fit


def _apply(points: np.ndarray, fit: tuple[float, np.ndarray]) -> np.ndarray:
    return points * fit[0] + fit[1]


def test_a_clip_inside_is_left_alone() -> None:
    pts = np.random.default_rng(0).uniform(10, 90, size=(5, 40, 2))
    scale, offset = canvas_fit(pts, 100)
    assert scale == 1.0 and not offset.any()


@pytest.mark.parametrize("seed", range(6))
def test_every_point_of_every_frame_ends_inside_with_one_transform(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-40, 160, size=(8, 30, 2)) * rng.uniform(0.3, 1.0)
    fit = canvas_fit(pts, 128, margin=0.02)
    out = _apply(pts, fit)
    assert out.min() >= 0.02 * 128 - 1e-9 and out.max() <= 0.98 * 128 + 1e-9
    assert 0 < fit[0] <= 1.0


def test_a_small_clip_over_one_edge_is_shifted_not_shrunk() -> None:
    pts = np.array([[[20.0, -15.0], [40.0, 30.0]], [[25.0, -5.0], [45.0, 40.0]]])  # a jump out of the top
    scale, offset = canvas_fit(pts, 100, margin=0.0)
    assert scale == 1.0 and offset[0] == 0 and offset[1] == pytest.approx(15.0)


def test_a_clip_larger_than_the_canvas_shrinks_just_enough() -> None:
    pts = np.array([[[0.0, 0.0], [200.0, 50.0]]])
    scale, offset = canvas_fit(pts, 100, margin=0.0)
    assert scale == pytest.approx(0.5)
    out = _apply(pts, (scale, offset))
    assert out[..., 0].min() == pytest.approx(0.0) and out[..., 0].max() == pytest.approx(100.0)


def test_content_fit_fills_the_canvas_with_the_clips_extent() -> None:
    from flexiclip.render.canvas_fit import FIT_MARGIN, content_fit

    rng = np.random.default_rng(1)
    small = 100.0 + 20.0 * rng.random((6, 30, 2)) * [1.0, 2.0]  # 20 x 40 px over all frames, off centre
    scale, offset = content_fit(small, 256)
    fitted = small * scale + offset
    lo, hi = fitted.reshape(-1, 2).min(0), fitted.reshape(-1, 2).max(0)
    assert scale > 5
    np.testing.assert_allclose(hi[1] - lo[1], (1 - 2 * FIT_MARGIN) * 256)  # the longer side fills it
    np.testing.assert_allclose((lo + hi) / 2, [128.0, 128.0])  # centred
