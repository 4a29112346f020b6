"""benchmarks.studies.nonrigid_motion and temporal_study: the non-rigid target fields, variants (fast, no rendering)."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.studies import nonrigid_motion as nm
from benchmarks.studies import temporal_study as ts

GRID = np.stack(np.meshgrid(np.linspace(40, 80, 9), np.linspace(30, 90, 13)), -1).reshape(-1, 2)
TRIANGLE = np.array([[0, 1, 9]])  # one small triangle of GRID: (40,30), (45,30), (40,35)


def signed_area(points: np.ndarray) -> np.ndarray:
    a, b, c = points[..., 0, :], points[..., 1, :], points[..., 2, :]
    return 0.5 * ((b - a)[..., 0] * (c - a)[..., 1] - (b - a)[..., 1] * (c - a)[..., 0])


@pytest.mark.parametrize("field", ["squash", "breathe", "bend"])
def test_first_and_last_frames_are_the_rest_points(field):
    out = {"squash": lambda: nm.squash_stretch(GRID, 16, 128),
           "breathe": lambda: nm.breathe(GRID, 16, np.array([60.0, 50.0]), 20.0),
           "bend": lambda: nm.bend_between(GRID, 16, np.array([45.0, 40.0]), np.array([75.0, 80.0]))}[field]()
    assert out.shape == (16, GRID.shape[0], 2) and np.isfinite(out).all()
    np.testing.assert_array_equal(out[0], GRID)
    np.testing.assert_array_equal(out[-1], GRID)
    assert np.abs(out - GRID).max() > 1.0  # it does move


def test_squash_stretch_keeps_area_and_is_not_a_rigid_motion():
    out = nm.squash_stretch(GRID, 21, 256)
    areas = signed_area(out[:, TRIANGLE[0]])
    np.testing.assert_allclose(areas, areas[0], rtol=1e-12)  # width × 1/height: area kept
    heights = out[..., 1].max(1) - out[..., 1].min(1)
    rest_height = np.ptp(GRID[:, 1])
    assert heights.max() > 1.05 * rest_height and heights.min() < 0.9 * rest_height  # stretch and squash
    landing = np.argmin(heights)
    assert np.isclose(out[landing, :, 1].max(), GRID[:, 1].max())  # squashed onto the ground


def test_breathe_scales_about_its_centre_only_near_it():
    centre = np.array([60.0, 50.0])
    out = nm.breathe(GRID, 9, centre, 10.0, amount=0.2, cycles=1)
    mid = out[4]  # sin²(π/2) = 1: the largest swell
    rel, moved = GRID - centre, mid - centre
    expected = 1.0 + 0.2 * np.exp(-(rel**2).sum(-1) / 200.0)
    np.testing.assert_allclose(moved, rel * expected[:, None], atol=1e-12)  # radial, Gaussian falloff
    far = np.linalg.norm(rel, axis=1) > 40
    assert np.abs(mid[far] - GRID[far]).max() < 0.05


def test_bend_keeps_both_ends_and_moves_across_the_segment():
    root, tip = np.array([45.0, 40.0]), np.array([75.0, 80.0])
    points = np.vstack([GRID, root, tip])
    out = nm.bend_between(points, 17, root, tip)
    np.testing.assert_allclose(out[:, -2], np.repeat(root[None], 17, 0), atol=1e-12)
    np.testing.assert_allclose(out[:, -1], np.repeat(tip[None], 17, 0), atol=1e-12)
    along = (tip - root) / np.linalg.norm(tip - root)
    np.testing.assert_allclose((out - points) @ along, 0.0, atol=1e-9)  # only across the segment
    middle = 0.5 * (root + tip)
    bent = nm.bend_between(middle[None], 5, root, tip)[1, 0]  # u = 1/4: the largest swing one way
    np.testing.assert_allclose(np.linalg.norm(bent - middle), 0.35 * 50.0, rtol=1e-12)


def test_variants_parse_and_bad_ones_are_refused():
    assert ts.parse_variants(["lr:optim.lr_temporal=0.01,temporal.window=8"]) == {
        "lr": ["optim.lr_temporal=0.01", "temporal.window=8"]}
    for bad in ["no-colon", "x:", ":a=1", "x:novalue", "flexiclip:optim.lr=1"]:
        with pytest.raises(SystemExit):
            ts.parse_variants([bad])
