"""DS, deformation smoothness of keypoint trajectories."""

from __future__ import annotations

import numpy as np

from flexiclip.metrics._arrays import ArrayLike, as_points, require_frames


def deformation_smoothness(keypoints: ArrayLike) -> float:
    """Deformation smoothness DS, in canvas pixels; **lower is smoother**.

    With displacements ``d_t = p_t − p_0`` from the first frame,

    ``DS = mean_{t=1..N−1, i} ‖d_t(i) − d_{t−1}(i)‖₂``

    which equals the mean per-frame step length ``‖p_t(i) − p_{t−1}(i)‖``:
    a keypoint moving at a constant velocity ``v`` px/frame has ``DS = |v|``.

    Parameters
    ----------
    keypoints : array-like or torch.Tensor
        ``(N, M, 2)`` keypoint positions in canvas pixels, ``N ≥ 2`` frames,
        ``M`` keypoints.

    Returns
    -------
    float
        DS in pixels per frame, ``≥ 0``.

    Raises
    ------
    ValueError
        On a shape other than ``(N, M, 2)``, fewer than 2 frames, or NaN/inf.
    """
    p = require_frames(as_points(keypoints, "keypoints", 3, "(N, M, 2)"), 2, "deformation_smoothness")
    d = p - p[:1]
    step = np.linalg.norm(d[1:] - d[:-1], axis=-1)  # (N-1, M)
    return float(step.mean())
