"""Least-squares affine map carrying a shape's rest points to their deformed positions.

Paint that is defined in user space (a gradient's axis, a pattern) cannot be
carried point by point like a path; it moves with its shape through the affine
map that best explains the shape's deformation. Vector frames and the Lottie
export use it for gradients.
"""

from __future__ import annotations

import numpy as np


def shape_affine_fit(rest_points: np.ndarray, points: np.ndarray, rcond: float = 1e-9) -> np.ndarray:
    """Affine maps ``x ↦ A x + b`` minimising ``Σ_p ‖A r_p + b − q_p‖²``.

    Parameters
    ----------
    rest_points : np.ndarray
        ``(P, 2)`` rest positions ``r_p`` (canvas px).
    points : np.ndarray
        ``(..., P, 2)`` deformed positions ``q_p`` (any leading batch shape, e.g. frames).
    rcond : float
        Relative cut-off of the rest points' spread below which a direction is
        treated as degenerate (collinear or coincident points): along it the map
        keeps the identity, so a lone point or a straight line yields a
        translation (plus the stretch along the line), never a blow-up.

    Returns
    -------
    np.ndarray
        ``(..., 2, 3)`` float64 matrices ``[A | b]``. Exact when the points moved
        by an affine map (and span the plane); the identity for ``points == rest_points``.
    """
    r = np.asarray(rest_points, dtype=np.float64)
    q = np.asarray(points, dtype=np.float64)
    if r.ndim != 2 or r.shape[1] != 2 or r.shape[0] == 0:
        raise ValueError(f"rest_points must be (P, 2) with P >= 1, got {r.shape}")
    if q.shape[-2:] != r.shape:
        raise ValueError(f"points must be (..., {r.shape[0]}, 2), got {q.shape}")
    r_mean = r.mean(axis=0)
    q_mean = q.mean(axis=-2)                                   # (..., 2)
    rc = r - r_mean                                            # (P, 2)
    qc = q - q_mean[..., None, :]                              # (..., P, 2)
    cov = rc.T @ rc                                            # (2, 2) symmetric PSD
    evals, evecs = np.linalg.eigh(cov)
    scale = max(float(evals.max()), 1e-300)
    keep = evals > rcond * scale
    inv = (evecs[:, keep] / evals[keep]) @ evecs[:, keep].T    # pseudo-inverse of cov
    null = evecs[:, ~keep] @ evecs[:, ~keep].T                 # projector on degenerate directions
    cross = np.einsum("...pi,pj->...ij", qc, rc)              # (..., 2, 2): Σ q_c r_cᵀ
    a = cross @ inv + null                                     # identity along degenerate directions
    b = q_mean - np.einsum("...ij,j->...i", a, r_mean)
    return np.concatenate([a, b[..., None]], axis=-1)


def homogeneous(affine: np.ndarray) -> np.ndarray:
    """``(..., 2, 3)`` affine maps ``[A | b]`` (e.g. from :func:`shape_affine_fit`) → ``(..., 3, 3)``."""
    a = np.asarray(affine, dtype=np.float64)
    out = np.zeros(a.shape[:-2] + (3, 3))
    out[..., :2, :] = a[..., :2, :]
    out[..., 2, 2] = 1.0
    return out
