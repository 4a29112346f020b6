"""VJ, vertex jitter of the final meshes."""

from __future__ import annotations

import numpy as np

from flexiclip.metrics._arrays import ArrayLike, as_points, require_frames


def vertex_jitter(vertices: ArrayLike) -> float:
    """Vertex jitter VJ, in px/frame²; **lower is steadier**.

    ``VJ = mean_{t=1..N−2, v} ‖V_{t+1}(v) − 2 V_t(v) + V_{t−1}(v)‖₂``

    the mean length of the second difference (acceleration) of every vertex of
    the final mesh. Unlike DS it sees everything the temporal correction does to
    the shape between keypoints. Motion at constant velocity has ``VJ = 0``; a
    vertex alternating ``±a`` about a rest position has ``VJ = 4a``.

    Parameters
    ----------
    vertices : array-like or torch.Tensor
        ``(N, V, 2)`` final vertex positions in canvas pixels, ``N ≥ 3``.

    Returns
    -------
    float
        VJ ``≥ 0``.

    Raises
    ------
    ValueError
        On a shape other than ``(N, V, 2)``, fewer than 3 frames, or NaN/inf.
    """
    v = require_frames(as_points(vertices, "vertices", 3, "(N, V, 2)"), 3, "vertex_jitter")
    acc = v[2:] - 2.0 * v[1:-1] + v[:-2]
    return float(np.linalg.norm(acc, axis=-1).mean())
