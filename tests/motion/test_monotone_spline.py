"""monotone_spline: exact at the knots, no overshoot between them, C¹, flat at turning keys."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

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


def _reference(x: np.ndarray, y: np.ndarray, periodic: bool) -> CubicHermiteSpline:
    """scipy's PCHIP slopes (the same Fritsch–Butland means) with the documented ends."""
    if periodic:  # one knot more on each side, across the wrap: knot 0's and knot n's slopes are then interior
        period, offset = x[-1] - x[0], y[-1] - y[0]
        xe = np.concatenate([[x[-2] - period], x, [x[1] + period]])
        ye = np.concatenate([[y[-2] - offset], y, [y[1] + offset]])
        slopes = PchipInterpolator(xe, ye).derivative()(xe)[1:-1]
    else:
        slopes = PchipInterpolator(x, y).derivative()(x)
        slopes[[0, -1]] = 0.0
    return CubicHermiteSpline(x, y, slopes)


@pytest.mark.parametrize("ends", ["clamped", "periodic"])
@pytest.mark.parametrize("seed", range(4))
def test_matches_the_pchip_hermite_reference(ends: str, seed: int) -> None:
    rng = np.random.default_rng(10 + seed)
    n = 4 + seed  # 4 to 7 knots, unequal spacing, not starting at 0
    x = 0.7 + np.cumsum(rng.uniform(0.05, 0.6, n))
    scale = [0.05, 1.0, 20.0, 0.3][seed]  # small secants too (products under 1)
    y = rng.normal(size=n) * scale
    if ends == "periodic":  # a closed loop, or one that winds; knot 0 on a rise, not a turning point
        y[-1] = y[0] + (2.5 * scale if seed % 2 else 0.0)
        y[1], y[-2] = y[0] + scale, y[-1] - 0.5 * scale
    reference = _reference(x, y, ends == "periodic")
    if ends == "periodic":
        assert abs(reference.derivative()(x[0])) > 0.1 * scale  # the wrap decides knot 0's slope
    u = np.linspace(x[0], x[-1], 401)
    np.testing.assert_allclose(monotone_spline(x, y, u, ends), reference(u),
                               rtol=0, atol=1e-12 * max(1.0, np.abs(y).max()))


def test_three_and_two_clamped_knots() -> None:
    x = np.array([0.0, 0.4, 1.0])
    y = np.array([0.0, 1.0, 3.0])  # a pass-through middle key
    u = np.linspace(0, 1, 101)
    np.testing.assert_allclose(monotone_spline(x, y, u), _reference(x, y, False)(u), rtol=0, atol=1e-12)
    two = monotone_spline(np.array([0.0, 2.0]), np.array([1.0, 3.0]), u * 2)  # smoothstep from 1 to 3
    np.testing.assert_allclose(two, 1.0 + 2.0 * u**2 * (3 - 2 * u), rtol=0, atol=1e-12)


def test_held_outside_clamped_and_wrapped_outside_periodic() -> None:
    x = np.array([1.0, 1.5, 3.0])  # a period of 2 that starts at 1
    y = np.array([[0.0, 5.0], [2.0, -1.0], [0.5, 4.0]])
    out = monotone_spline(x, y, np.array([-3.0, 0.9, 3.2, 10.0]))
    np.testing.assert_array_equal(out, y[[0, 0, -1, -1]])
    inside = np.array([1.2, 2.1, 2.9])
    for turns in (-2, 1, 3):
        np.testing.assert_allclose(monotone_spline(x, y, inside + 2.0 * turns, "periodic"),
                                   monotone_spline(x, y, inside, "periodic") + turns * (y[-1] - y[0]),
                                   rtol=0, atol=1e-12)


def test_held_keys_are_flat_finite_and_quiet() -> None:
    x = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    y = np.array([0.0, -0.0, 0.0, 2.0, 2.0])  # a key held at zero (one a mirrored -0.0), then at 2
    u = np.linspace(0, 4, 81)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no division warning from the flat intervals
        for ends in ("clamped", "periodic"):
            v = monotone_spline(x, y, u, ends)
            assert np.isfinite(v).all()
            np.testing.assert_array_equal(v[u <= 2.0], 0.0)  # a held key does not move
            np.testing.assert_allclose(v[u >= 3.0], 2.0, rtol=0, atol=1e-15)


def test_value_shapes_follow_the_knot_values() -> None:
    x = np.array([0.0, 1.0, 2.0])
    u = np.linspace(0, 2, 7)
    assert monotone_spline(x, np.array([0.0, 1.0, 0.0]), u).shape == (7,)
    rng = np.random.default_rng(3)
    y = rng.normal(size=(3, 2, 4))
    v = monotone_spline(x, y, u)
    assert v.shape == (7, 2, 4) and v.dtype == np.float64
    np.testing.assert_allclose(v[:, 1, 2], monotone_spline(x, y[:, 1, 2], u), rtol=0, atol=0)
    low = monotone_spline(x.astype(np.float32), y.astype(np.float32), u.astype(np.float32))
    assert low.dtype == np.float64
