"""cubic_spline: scipy's CubicSpline without importing it, and the maths of its ends."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from flexiclip.motion.cubic_spline import cubic_spline


@pytest.mark.parametrize(("ends", "knots"), [(e, k) for e in ("clamped", "periodic") for k in (2, 3, 4, 7, 12)
                                             if not (e == "periodic" and k < 3)])  # periodic needs 3 knots
def test_matches_scipy(ends: str, knots: int) -> None:
    rng = np.random.default_rng(knots)
    x = np.sort(rng.uniform(0, 1, knots))
    x[0], x[-1] = 0.0, 1.0
    y = rng.normal(size=(knots, 5, 2)) * 30
    if ends == "periodic":
        y[-1] = y[0]
    u = np.linspace(-0.2, 1.2, 61)
    expected = CubicSpline(x, y, axis=0, bc_type=ends)(u if ends == "clamped" else np.mod(u, 1.0))
    np.testing.assert_allclose(cubic_spline(x, y, u, ends), expected, rtol=0, atol=1e-9)


def test_the_ends_and_the_knots() -> None:
    x = np.array([0.0, 0.3, 0.55, 1.0])
    y = np.array([1.0, -2.0, 4.0, 1.0])
    eps = 1e-6
    clamped = lambda t: cubic_spline(x, y, np.atleast_1d(t), "clamped")[0]  # noqa: E731
    np.testing.assert_allclose(cubic_spline(x, y, x, "clamped"), y, atol=1e-12)  # through the knots
    assert abs(clamped(eps) - clamped(0.0)) / eps < 1e-3  # zero slope at both ends (interior slopes ~20)
    assert abs(clamped(1.0) - clamped(1.0 - eps)) / eps < 1e-3
    periodic = lambda t: cubic_spline(x, y, np.atleast_1d(t), "periodic")[0]  # noqa: E731
    d0 = (periodic(eps) - periodic(-eps)) / (2 * eps)
    d1 = (periodic(1.0 + eps) - periodic(1.0 - eps)) / (2 * eps)
    np.testing.assert_allclose(d0, d1, atol=1e-6)  # C1 across the wrap
    # a cubic with zero end slopes is reproduced exactly by the clamped spline
    t = np.linspace(0, 1, 9)
    cubic = 3 * t**2 - 2 * t**3  # smoothstep: slopes 0 at 0 and 1
    np.testing.assert_allclose(cubic_spline(t, cubic, np.linspace(0, 1, 101), "clamped"),
                               3 * np.linspace(0, 1, 101) ** 2 - 2 * np.linspace(0, 1, 101) ** 3, atol=1e-12)


def test_bad_knots_raise() -> None:
    with pytest.raises(ValueError, match="strictly increasing"):
        cubic_spline(np.array([0.0, 0.5, 0.5, 1.0]), np.zeros(4), np.zeros(1))
    with pytest.raises(ValueError, match="y\\[-1\\] == y\\[0\\]"):
        cubic_spline(np.array([0.0, 0.5, 1.0]), np.array([0.0, 1.0, 2.0]), np.zeros(1), "periodic")


def test_clamped_is_the_default_and_a_shifted_period_wraps_like_scipy() -> None:
    rng = np.random.default_rng(5)
    x = np.array([0.5, 0.9, 1.4, 2.0, 2.5])  # a period that does not start at 0
    y = rng.normal(size=(5, 3)) * 10
    u = np.linspace(-1.0, 4.0, 41)
    np.testing.assert_array_equal(cubic_spline(x, y, u), cubic_spline(x, y, u, "clamped"))
    y[-1] = y[0]
    expected = CubicSpline(x, y, axis=0, bc_type="periodic")(x[0] + np.mod(u - x[0], x[-1] - x[0]))
    np.testing.assert_allclose(cubic_spline(x, y, u, "periodic"), expected, rtol=0, atol=1e-9)


def test_the_periodic_errors_say_what_is_wrong() -> None:
    with pytest.raises(ValueError, match="^a periodic spline needs at least 3 knots$"):
        cubic_spline(np.array([0.0, 1.0]), np.array([1.0, 1.0]), np.zeros(1), "periodic")
    with pytest.raises(ValueError, match="^a periodic spline needs y\\[-1\\] == y\\[0\\]$"):
        cubic_spline(np.array([0.0, 0.5, 1.0]), np.array([0.0, 1.0, 2.0]), np.zeros(1), "periodic")
