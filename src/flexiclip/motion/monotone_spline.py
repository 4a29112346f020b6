"""Monotone piecewise-cubic interpolation (Fritsch–Carlson), clamped or periodic ends."""

from __future__ import annotations

import numpy as np

from flexiclip.motion.spline_knots import spline_knots

__all__ = ["monotone_spline"]


def _knot_slopes(secant: np.ndarray, h: np.ndarray, periodic: bool) -> np.ndarray:
    """Fritsch–Carlson knot slopes from the ``(n, D)`` secants of ``(n,)`` intervals ``h``.

    An interior knot between secants of the same sign gets their weighted harmonic
    mean (Fritsch & Butland 1984, as in PCHIP), which keeps every piece within its
    knots' values; a knot between secants of opposite sign (or next to a flat
    interval) is an extremum and gets slope 0. Clamped ends get slope 0; periodic
    ends treat knot ``n`` as knot 0 and its neighbours across the wrap. A flat
    interval (a held key) raises no floating-point warning. Returns ``(n + 1, D)``.
    """
    if periodic:
        s_before, s_after = np.roll(secant, 1, axis=0), secant  # knot i sits between s[i-1] and s[i]
        h_before, h_after = np.roll(h, 1), h
    else:
        s_before, s_after = secant[:-1], secant[1:]
        h_before, h_after = h[:-1], h[1:]
    w1 = (2 * h_after + h_before)[:, None]
    w2 = (h_after + 2 * h_before)[:, None]
    same = (s_before * s_after) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        harmonic = (w1 + w2) / (w1 / s_before + w2 / s_after)
    inner = np.where(same, harmonic, 0.0)
    if periodic:
        return np.concatenate([inner, inner[:1]], axis=0)
    zero = np.zeros((1, secant.shape[1]))
    return np.concatenate([zero, inner, zero], axis=0)  # two knots: no inner knot, an empty (0, D) inner


def monotone_spline(x: np.ndarray, y: np.ndarray, u: np.ndarray, ends: str = "clamped") -> np.ndarray:
    """Evaluate the monotone C¹ cubic Hermite interpolant through ``(x_i, y_i)`` at ``u``.

    Between two knots the curve stays within ``[min(y_i, y_{i+1}), max(y_i, y_{i+1})]``
    (no overshoot), every knot where the data turn is a flat extremum (slow in,
    slow out), and the curve passes through every knot exactly.

    Parameters
    ----------
    x : np.ndarray
        ``(n + 1,)`` strictly increasing knots, ``n >= 1``.
    y : np.ndarray
        ``(n + 1, ...)`` values at the knots. With ``"periodic"`` the curve repeats with
        period ``x_n − x_0`` and *offset* ``y_n − y_0`` (0 for a closed loop; a whole
        turn for an angle that winds once), so knot ``n``'s slope is knot 0's.
    u : np.ndarray
        ``(P,)`` where to evaluate; outside ``[x_0, x_n]`` the value is held at the
        end knot (clamped) or wrapped into the period (periodic, plus the offset
        per period).
    ends : str
        ``"clamped"`` (zero slope at both ends) or ``"periodic"``.

    Returns
    -------
    np.ndarray
        ``(P, ...)`` float64.
    """
    x, y, u, h, flat = spline_knots(x, y, u, ends)
    n = len(x) - 1
    secant = np.diff(flat, axis=0) / h[:, None]
    slopes = _knot_slopes(secant, h, ends == "periodic")
    shift = np.zeros((len(u), 1))
    if ends == "periodic":
        period = x[n] - x[0]
        turns = np.floor((u - x[0]) / period)
        u = u - turns * period
        shift = turns[:, None] * (flat[n] - flat[0])[None, :]
    else:
        u = np.clip(u, x[0], x[n])
    piece = np.clip(np.searchsorted(x, u, side="right") - 1, 0, n - 1)
    hp = h[piece][:, None]
    s = ((u - x[piece])[:, None]) / hp
    h00, h10 = (1 + 2 * s) * (1 - s) ** 2, s * (1 - s) ** 2
    h01, h11 = s**2 * (3 - 2 * s), s**2 * (s - 1)
    value = (h00 * flat[piece] + h10 * hp * slopes[piece] + h01 * flat[piece + 1] + h11 * hp * slopes[piece + 1])
    out: np.ndarray = (value + shift).reshape((len(u),) + y.shape[1:])
    return out
