"""Drop outline vertices that crowd each other or a fixed point (they force tiny triangles)."""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

__all__ = ["drop_close_ring_vertices"]


def _thin_ring(xy: np.ndarray, spacing: float, fixed: np.ndarray) -> np.ndarray:
    """``(n, 2)`` open ring → its vertices with none within ``spacing`` of the last kept one
    (the ring's closing pair included) nor of a fixed point; fewer than 3 left gives ``xy``."""
    if len(fixed):
        d = np.linalg.norm(xy[:, None, :] - fixed[None], axis=-1).min(axis=1)
        far = d >= spacing
        if far.sum() >= 3:
            xy = xy[far]
    keep = [0]
    for i in range(1, len(xy)):
        if np.hypot(*(xy[i] - xy[keep[-1]])) >= spacing:
            keep.append(i)
    while len(keep) > 3 and np.hypot(*(xy[keep[-1]] - xy[keep[0]])) < spacing:
        keep.pop()
    return xy[keep] if len(keep) >= 3 else xy


def drop_close_ring_vertices(poly: Polygon, spacing: float, fixed: np.ndarray | None = None) -> Polygon:
    """The polygon with no two consecutive outline vertices closer than ``spacing``.

    Outlines built from unions and offsets (a silhouette grown to cover a Bézier
    control point, two shapes that nearly meet) can carry vertices a hundredth of
    a pixel apart. A quality triangulation keeps every input vertex, so each such
    pair becomes a cluster of tiny faces, and a tiny face turns any sub-pixel
    wobble of the deformation into a huge stretch. Walking each ring, a vertex
    within ``spacing`` of the last kept one is dropped, and so is one within
    ``spacing`` of a fixed point (a keypoint that must become a vertex). A ring
    left with fewer than 3 vertices keeps its own; if the thinned polygon is
    invalid or no longer contains every fixed point strictly inside, the input is
    returned unchanged.

    Parameters
    ----------
    poly : Polygon
        A valid polygon, canvas pixels.
    spacing : float
        Smallest distance between kept consecutive outline vertices, canvas pixels
        (``<= 0`` returns ``poly``).
    fixed : np.ndarray, optional
        ``(K, 2)`` points that must stay strictly inside.

    Returns
    -------
    Polygon
        The thinned polygon, or ``poly``.
    """
    if spacing <= 0 or poly.is_empty:
        return poly
    pts = np.zeros((0, 2)) if fixed is None else np.asarray(fixed, dtype=np.float64).reshape(-1, 2)
    rings = [np.asarray(r.coords, dtype=np.float64)[:-1] for r in (poly.exterior, *poly.interiors)]
    thinned = [_thin_ring(xy, spacing, pts) for xy in rings]
    if all(len(a) == len(b) for a, b in zip(rings, thinned)):
        return poly
    out = Polygon(thinned[0], thinned[1:])
    if not out.is_valid or out.is_empty:
        return poly
    if len(pts):
        inside = shapely.contains_xy(out, pts[:, 0], pts[:, 1])
        clear = shapely.distance(out.exterior, shapely.points(pts)) > 0
        if not (inside.all() and np.all(clear)):
            return poly
    return out
