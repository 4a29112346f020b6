"""One scale and offset for a whole clip, so every frame's figure stays inside the canvas."""

from __future__ import annotations

import numpy as np

__all__ = ["canvas_fit", "content_fit", "FIT_MARGIN"]

#: ``--fit``: the border kept free on each side, as a fraction of the canvas side.
FIT_MARGIN = 0.05


def canvas_fit(points: np.ndarray, size: float, margin: float = 0.01) -> tuple[float, np.ndarray]:
    """The similarity ``p ↦ s·p + t`` (``s ≤ 1``) that brings every point inside the canvas.

    Points already inside ``[margin·size, (1 − margin)·size]²`` give the identity. Otherwise
    the clip is first shrunk about the canvas centre just enough for its extent to fit
    (``s < 1`` only when it is larger than the canvas), then shifted the least distance that
    puts it inside. One transform for every frame: the motion itself is unchanged, only
    framed.

    Parameters
    ----------
    points : np.ndarray
        ``(..., 2)`` positions over the whole clip (e.g. ``(N, V, 2)`` mesh vertices), canvas px.
    size : float
        Canvas side (px).
    margin : float
        Border kept free on each side, as a fraction of ``size``.

    Returns
    -------
    scale : float
        ``s`` in ``(0, 1]``.
    offset : np.ndarray
        ``(2,)`` ``t``, px.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    pts = pts[np.isfinite(pts).all(axis=1)]
    lo_bound, hi_bound = margin * size, (1.0 - margin) * size
    if len(pts) == 0:
        return 1.0, np.zeros(2)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    if (lo >= lo_bound - 1e-9).all() and (hi <= hi_bound + 1e-9).all():
        return 1.0, np.zeros(2)
    room = hi_bound - lo_bound
    extent = np.maximum(hi - lo, 1e-9)
    scale = float(min(1.0, *(room / extent)))
    centre = np.full(2, size / 2.0)
    offset = centre * (1.0 - scale)  # shrink about the canvas centre
    lo, hi = lo * scale + offset, hi * scale + offset
    offset = offset + np.where(lo < lo_bound, lo_bound - lo, 0.0) + np.where(hi > hi_bound, hi_bound - hi, 0.0)
    return scale, offset


def content_fit(points: np.ndarray, size: float, margin: float = FIT_MARGIN) -> tuple[float, np.ndarray]:
    """The similarity ``p ↦ s·p + t`` that makes the clip's extent fill the canvas (``--fit``).

    The bounding box of every point of every frame, centred, its longer side scaled to
    ``(1 − 2 margin) · size``: a small drawing is zoomed in (``s > 1``), one that leaves
    the canvas shrunk. One transform for the whole clip, so the motion is only framed.

    Parameters
    ----------
    points : np.ndarray
        ``(..., 2)`` positions over the whole clip, canvas px.
    size : float
        Canvas side (px).
    margin : float
        Border on each side, a fraction of ``size`` (default :data:`FIT_MARGIN`).

    Returns
    -------
    scale : float
        ``s > 0``.
    offset : np.ndarray
        ``(2,)`` ``t``, px.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) == 0:
        return 1.0, np.zeros(2)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    scale = float((1.0 - 2.0 * margin) * size / max(float((hi - lo).max()), 1e-9))
    offset = np.full(2, size / 2.0) - scale * (lo + hi) / 2.0
    return scale, offset
