"""Interpolating cubic splines with clamped or periodic ends (the in-between key poses)."""

from __future__ import annotations

import numpy as np

from flexiclip.motion.spline_knots import spline_knots


def cubic_spline(x: np.ndarray, y: np.ndarray, u: np.ndarray, ends: str = "clamped") -> np.ndarray:
    """Evaluate the C² cubic spline through ``(x_i, y_i)`` at ``u``.

    The second derivatives ``M_i`` at the knots solve the usual linear system
    ``h_{i−1} M_{i−1} + 2 (h_{i−1} + h_i) M_i + h_i M_{i+1} = 6 (s_i − s_{i−1})``
    (``h_i = x_{i+1} − x_i``, ``s_i = (y_{i+1} − y_i) / h_i``), closed by the ends:

    * ``"clamped"``: zero first derivative at ``x_0`` and ``x_n``;
    * ``"periodic"``: ``y_n = y_0`` and the spline's first and second derivatives
      wrap around (``M_n = M_0``).

    The same spline as ``scipy.interpolate.CubicSpline(x, y, bc_type=ends)`` (to
    rounding), without importing scipy's interpolation and optimisation packages
    (~0.15 s of every keyframes run). The systems are a few keys wide and solved densely.

    Parameters
    ----------
    x : np.ndarray
        ``(n + 1,)`` strictly increasing knots, ``n >= 1`` (``n >= 2`` periodic).
    y : np.ndarray
        ``(n + 1, ...)`` values at the knots; with ``"periodic"`` ``y[-1]`` must equal ``y[0]``.
    u : np.ndarray
        ``(P,)`` where to evaluate; outside ``[x_0, x_n]`` the end pieces are extended
        (periodic: wrapped into the period).
    ends : str
        ``"clamped"`` or ``"periodic"``.

    Returns
    -------
    np.ndarray
        ``(P, ...)`` spline values, float64.
    """
    x, y, u, h, flat = spline_knots(x, y, u, ends)
    n = len(x) - 1
    slope = np.diff(flat, axis=0) / h[:, None]  # (n, D)
    if ends == "clamped":
        a = np.zeros((n + 1, n + 1))
        rhs = np.zeros_like(flat)
        a[0, 0], a[0, 1], rhs[0] = 2 * h[0], h[0], 6 * slope[0]
        a[n, n - 1], a[n, n], rhs[n] = h[n - 1], 2 * h[n - 1], -6 * slope[n - 1]
        for i in range(1, n):
            a[i, i - 1], a[i, i], a[i, i + 1] = h[i - 1], 2 * (h[i - 1] + h[i]), h[i]
            rhs[i] = 6 * (slope[i] - slope[i - 1])
        second = np.linalg.solve(a, rhs)
    else:
        if n < 2:
            raise ValueError("a periodic spline needs at least 3 knots")
        if not np.allclose(flat[0], flat[n]):
            raise ValueError("a periodic spline needs y[-1] == y[0]")
        a = np.zeros((n, n))
        rhs = np.zeros((n, flat.shape[1]))
        for i in range(n):  # knot i, its neighbours i-1 and i+1 taken modulo n
            before = h[i - 1]  # h[-1] is the last interval: the wrap
            a[i, (i - 1) % n] += before
            a[i, i] += 2 * (before + h[i])
            a[i, (i + 1) % n] += h[i]
            rhs[i] = 6 * (slope[i] - slope[i - 1])
        second = np.linalg.solve(a, rhs)
        second = np.concatenate([second, second[:1]])
        u = x[0] + np.mod(u - x[0], x[n] - x[0])
    piece = np.clip(np.searchsorted(x, u, side="right") - 1, 0, n - 1)
    x0, hp = x[piece], h[piece]
    left, right = (x0 + hp - u)[:, None], (u - x0)[:, None]
    m0, m1 = second[piece], second[piece + 1]
    y0, y1 = flat[piece], flat[piece + 1]
    hp = hp[:, None]
    value: np.ndarray = ((m0 * left**3 + m1 * right**3) / (6 * hp) + (y0 / hp - m0 * hp / 6) * left
                         + (y1 / hp - m1 * hp / 6) * right)
    return value.reshape((len(u),) + y.shape[1:])
