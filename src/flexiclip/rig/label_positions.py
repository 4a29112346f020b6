"""Where to write each part's name on a picture of the rig (for ``mesh.png``)."""

from __future__ import annotations

import numpy as np

from flexiclip.rig.body import Body

__all__ = ["part_label_positions"]


def part_label_positions(keypoints: np.ndarray, body: Body) -> list[tuple[str, tuple[float, float]]]:
    """One ``(text, (x, y))`` per part: its name at the middle of its chain, in canvas pixels.

    Parameters
    ----------
    keypoints : np.ndarray
        ``(M, 2)`` canvas pixels (the rig's keypoints).
    body : Body
        The rig's labels (:func:`flexiclip.rig.body_labels.body_of`).

    Returns
    -------
    list[tuple[str, tuple[float, float]]]
        In ``body.parts`` order; the point is the mean of the part's chain
        keypoints (of its base too for a one-keypoint part, so the text sits on
        the bone rather than on the keypoint's marker).
    """
    kp = np.asarray(keypoints, dtype=np.float64)
    out: list[tuple[str, tuple[float, float]]] = []
    for part in body.parts:
        pts = kp[list(part.chain)]
        pivot = part.pivot(kp)
        if len(part.chain) == 1 and pivot is not None:
            pts = np.vstack([pts, pivot])
        x, y = pts.mean(axis=0)
        out.append((part.name, (float(x), float(y))))
    return out
