"""monotone_spline: exact at the knots, no overshoot between them, C¹, flat at turning keys."""

from __future__ import annotations

import numpy as np
import pytest

from flexiclip.motion.monotone_spline import monotone_spline


def _pieces(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    return np.clip(np.searchsorted(x, u, side="right") - 1, 0, len(x) - 2)


@pytest.mark.parametrize("ends", ["clamped", "periodic"])
@pytest.mark.parametrize("seed", range(5))
def test_exact_at_knots_and_within_neighbours(ends: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    x = np.sort(rng.random(8)) * 3
    y = rng.normal(size=(8, 3)) * 10
    if ends == "periodic":
        y[-1] = y[0]
    np.testing.assert_allclose(monotone_spline(x, y, x, ends), y, atol=1e-12)
    u = np.linspace(x[0], x[-1], 997)
    v = monotone_spline(x, y, u, ends)
    p = _pieces(x, u)
    lo, hi = np.minimum(y[p], y[p + 1]), np.maximum(y[p], y[p + 1])
    assert (v >= lo - 1e-9).all() and (v <= hi + 1e-9).all()


def test_monotone_data_give_a_monotone_curve() -> None:
    x = np.array([0.0, 0.1, 0.5, 0.55, 1.0])
    y = np.array([0.0, 5.0, 5.5, 20.0, 21.0])
    v = monotone_spline(x, y, np.linspace(0, 1, 500))
    assert (np.diff(v) >= -1e-12).all()


def test_c1_and_flat_turning_points() -> None:
    x = np.array([0.0, 1.0, 2.0, 3.0])
    y = np.array([0.0, 2.0, -1.0, 0.5])
    eps = 1e-6
    for k in (1.0, 2.0):  # turning keys: slope 0 on both sides (ease in, ease out)
        left = (monotone_spline(x, y, np.array([k]))[0] - monotone_spline(x, y, np.array([k - eps]))[0]) / eps
        right = (monotone_spline(x, y, np.array([k + eps]))[0] - monotone_spline(x, y, np.array([k]))[0]) / eps
        assert abs(left) < 1e-4 and abs(right) < 1e-4
    y2 = np.array([0.0, 1.0, 3.0, 3.5])  # a pass-through key: the same slope from both sides, not zero
    left = (monotone_spline(x, y2, np.array([1.0]))[0] - monotone_spline(x, y2, np.array([1.0 - eps]))[0]) / eps
    right = (monotone_spline(x, y2, np.array([1.0 + eps]))[0] - monotone_spline(x, y2, np.array([1.0]))[0]) / eps
    assert left > 0.5 and abs(left - right) < 1e-4


def test_periodic_wraps_with_an_offset() -> None:
    x = np.array([0.0, 0.5, 1.0])
    y = np.array([0.0, np.pi, 2 * np.pi])  # an angle winding once per period
    u = np.array([0.25, 1.25, 2.25])
    v = monotone_spline(x, y, u, "periodic")
    np.testing.assert_allclose(np.diff(v), 2 * np.pi, atol=1e-12)


def test_bad_knots_are_refused() -> None:
    with pytest.raises(ValueError):
        monotone_spline(np.array([0.0, 0.0, 1.0]), np.zeros(3), np.zeros(1))
    with pytest.raises(ValueError):
        monotone_spline(np.array([0.0, 1.0]), np.zeros(2), np.zeros(1), "natural")
