"""Mapping a drawing's view box onto the square canvas."""

from __future__ import annotations

import numpy as np


def viewbox_to_canvas(viewbox: tuple[float, float, float, float], size: int) -> np.ndarray:
    """Affine map from view-box units to canvas pixels, keeping aspect ratio, centred.

    Parameters
    ----------
    viewbox : tuple of float
        ``(x, y, width, height)`` of the drawing (its ``viewBox``, or its bounds
        when it has none). Width and height must be positive.
    size : int
        Canvas side in pixels.

    Returns
    -------
    np.ndarray
        ``(3, 3)`` float64 homogeneous matrix ``M`` with ``[u, v, 1]ᵀ = M [x, y, 1]ᵀ``.
        A view box ``0 0 size size`` gives the identity.
    """
    x, y, w, h = (float(c) for c in viewbox)
    if not (w > 0 and h > 0 and np.isfinite([x, y, w, h]).all()):
        raise ValueError(f"view box must have positive finite size, got {viewbox}")
    s = size / max(w, h)
    tx = (size - s * w) / 2.0 - s * x
    ty = (size - s * h) / 2.0 - s * y
    return np.array([[s, 0.0, tx], [0.0, s, ty], [0.0, 0.0, 1.0]])


def apply_affine(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a ``(3, 3)`` homogeneous affine ``matrix`` to ``(..., 2)`` points."""
    moved: np.ndarray = points @ matrix[:2, :2].T + matrix[:2, 2]
    return moved
