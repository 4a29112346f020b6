"""spline_knots: the key-pose splines' checked inputs, as float64, with the spacing and flat values."""

from __future__ import annotations

import numpy as np
import pytest

from flexiclip.motion.spline_knots import spline_knots


def test_inputs_become_float64_with_spacing_and_flat_values() -> None:
    x = np.array([0, 1, 3], dtype=np.int32)
    y = np.arange(18, dtype=np.float32).reshape(3, 2, 3) / 7
    u = np.array([[0.25, 1.5], [2.0, 2.75]], dtype=np.float32)  # any shape: flattened
    xs, ys, us, h, flat = spline_knots(x, y, u, "clamped")
    for a in (xs, ys, us, h, flat):
        assert a.dtype == np.float64
    assert us.shape == (4,) and ys.shape == (3, 2, 3) and flat.shape == (3, 6)
    np.testing.assert_array_equal(h, [1.0, 2.0])
    np.testing.assert_array_equal(flat, y.astype(np.float64).reshape(3, 6))
    np.testing.assert_array_equal(us, u.astype(np.float64).reshape(-1))
    assert spline_knots(x, y[:, 0, 0], np.float32(0.5), "periodic")[4].shape == (3, 1)  # a scalar u, 1-D values


def test_bad_inputs_are_refused_with_the_reason() -> None:
    shapes = r"need \(n\+1,\) knots and \(n\+1, \.\.\.\) values with n >= 1, got "
    with pytest.raises(ValueError, match=shapes + r"\(3,\) and \(4, 2\)"):
        spline_knots(np.arange(3.0), np.zeros((4, 2)), np.zeros(1), "clamped")  # one value too many
    with pytest.raises(ValueError, match=shapes + r"\(1,\) and \(1,\)"):
        spline_knots(np.zeros(1), np.zeros(1), np.zeros(1), "clamped")  # one knot: no interval
    with pytest.raises(ValueError, match=shapes + r"\(3, 1\) and \(3,\)"):
        spline_knots(np.arange(3.0)[:, None], np.zeros(3), np.zeros(1), "clamped")  # knots not 1-D
    with pytest.raises(ValueError, match="^spline knots must be strictly increasing$"):
        spline_knots(np.array([0.0, 1.0, 1.0]), np.zeros(3), np.zeros(1), "clamped")
    with pytest.raises(ValueError, match="^ends must be 'clamped' or 'periodic', got 'natural'$"):
        spline_knots(np.arange(3.0), np.zeros(3), np.zeros(1), "natural")
