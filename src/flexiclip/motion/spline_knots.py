"""The checked inputs shared by the key-pose splines (cubic and monotone)."""

from __future__ import annotations

import numpy as np

__all__ = ["spline_knots"]


def spline_knots(x: np.ndarray, y: np.ndarray, u: np.ndarray,
                 ends: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Knots, values and evaluation points as float64, with the knot spacing and flat values.

    Parameters
    ----------
    x : np.ndarray
        ``(n + 1,)`` strictly increasing knots, ``n >= 1``.
    y : np.ndarray
        ``(n + 1, ...)`` values at the knots.
    u : np.ndarray
        ``(P,)`` where to evaluate.
    ends : str
        ``"clamped"`` or ``"periodic"``.

    Returns
    -------
    x, y, u, h, flat : np.ndarray
        ``(n + 1,)``, ``(n + 1, ...)``, ``(P,)``, the spacing ``(n,)`` and ``y`` as ``(n + 1, D)``.

    Raises
    ------
    ValueError
        On shapes that do not match, knots that do not increase, or unknown ends.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64).reshape(-1)
    n = len(x) - 1
    if x.ndim != 1 or n < 1 or y.shape[0] != n + 1:
        raise ValueError(f"need (n+1,) knots and (n+1, ...) values with n >= 1, got {x.shape} and {y.shape}")
    h = np.diff(x)
    if not (h > 0).all():
        raise ValueError("spline knots must be strictly increasing")
    if ends not in ("clamped", "periodic"):
        raise ValueError(f"ends must be 'clamped' or 'periodic', got {ends!r}")
    return x, y, u, h, y.reshape(n + 1, -1)
