"""AE, animation energy of keypoint trajectories."""

from __future__ import annotations

import numpy as np

from flexiclip.metrics._arrays import ArrayLike, as_points


def animation_energy(keypoints: ArrayLike) -> float:
    """Animation energy AE, in squared canvas pixels; **higher is livelier**.

    ``AE = mean_{t=0..N−1, i} ‖p_t(i) − p_0(i)‖₂²``

    The mean runs over all ``N`` frames including frame 0 (which contributes
    0), so a keypoint moving at constant velocity ``v`` px/frame has
    ``AE = |v|² · mean_t t² = |v|² (N − 1)(2N − 1) / 6``.

    Parameters
    ----------
    keypoints : array-like or torch.Tensor
        ``(N, M, 2)`` keypoint positions in canvas pixels.

    Returns
    -------
    float
        AE in px², ``≥ 0`` (0 for a static clip or a single frame).

    Raises
    ------
    ValueError
        On a shape other than ``(N, M, 2)`` or NaN/inf.
    """
    p = as_points(keypoints, "keypoints", 3, "(N, M, 2)")
    sq = np.sum((p - p[:1]) ** 2, axis=-1)  # (N, M)
    return float(sq.mean())
