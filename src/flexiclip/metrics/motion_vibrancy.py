"""MV, motion vibrancy of keypoint trajectories."""

from __future__ import annotations

import numpy as np

from flexiclip.metrics._arrays import ArrayLike, as_points


def motion_vibrancy(keypoints: ArrayLike) -> float:
    """Motion vibrancy MV, in canvas pixels; **higher is livelier**.

    For each keypoint ``i`` the spread of its position over time is

    ``σ(i) = sqrt(Var_t[x_t(i)] + Var_t[y_t(i)])``

    with population variances (divide by ``N``), i.e. the RMS distance of the
    keypoint to its mean position ``p̄(i)``; ``MV = mean_i σ(i)``. A keypoint
    alternating between ``x = +a`` and ``x = −a`` (even ``N``) has
    ``σ = a``; a static clip has ``MV = 0``.

    Parameters
    ----------
    keypoints : array-like or torch.Tensor
        ``(N, M, 2)`` positions of the ``M`` keypoints over ``N`` frames, canvas pixels.

    Returns
    -------
    float
        MV in pixels, ``≥ 0``.

    Raises
    ------
    ValueError
        On a shape other than ``(N, M, 2)`` or NaN/inf.
    """
    p = as_points(keypoints, "keypoints", 3, "(N, M, 2)")
    centred = p - p.mean(axis=0, keepdims=True)
    sigma = np.sqrt(np.mean(np.sum(centred**2, axis=-1), axis=0))  # (M,)
    return float(sigma.mean())
