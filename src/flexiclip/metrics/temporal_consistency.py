"""TC, temporal consistency of rendered frames."""

from __future__ import annotations

import numpy as np

from flexiclip.metrics._arrays import ArrayLike, frames_to_255, require_frames


def temporal_consistency(frames: ArrayLike) -> float:
    """Temporal consistency TC, on the 0–255 intensity scale; **lower is steadier**.

    ``TC = mean_{t=1..N−1} mean_{y, x, c} |X_t − X_{t−1}|``

    (the mean absolute difference of consecutive frames over every pixel and
    RGB channel). Float frames in ``[0, 1]`` are scaled by 255 first, so the
    value does not depend on the input dtype.

    Parameters
    ----------
    frames : array-like or torch.Tensor
        ``(N, H, W, 3)`` RGB frames, ``N ≥ 2``; ``uint8`` or float in ``[0, 1]``.

    Returns
    -------
    float
        TC in ``[0, 255]``; 0 for a static clip.

    Raises
    ------
    ValueError
        On a wrong shape or dtype, float values outside ``[0, 1]``, or fewer
        than 2 frames.
    """
    x = require_frames(frames_to_255(frames), 2, "temporal_consistency")
    total = 0.0
    for t in range(1, x.shape[0]):  # frame by frame: no (N-1)xHxWx3 temporary
        total += float(np.abs(x[t] - x[t - 1]).mean())
    return total / (x.shape[0] - 1)
