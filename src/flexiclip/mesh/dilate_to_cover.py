"""Grow a silhouette just enough to contain a set of points."""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

from flexiclip.errors import MeshError
from flexiclip.mesh.mesh_config import CAPSULE_RADIUS, DILATION_CAP, DILATION_MARGIN, MIN_DILATION

#: Mitre length limit of the offset, in multiples of the distance: corners turning
#: by up to 120° stay sharp (interior angle ≥ 60°), sharper ones are bevelled.
MITRE_LIMIT = 2.0


def dilate_to_cover(
    region: MultiPolygon,
    points: np.ndarray,
    margin: float = DILATION_MARGIN,
    min_dilation: float = MIN_DILATION,
    cap: float = DILATION_CAP,
    capsule_radius: float = CAPSULE_RADIUS,
    arc_segments: int = 2,
) -> MultiPolygon:
    """Dilate ``region`` so that every point lies inside it with clearance.

    The region is offset with mitred joins limited at ``MITRE_LIMIT`` times
    the distance (sharper corners are bevelled), which leaves every convex
    corner at least 60° wide, so the quality triangulation meets no sharp
    input angle, and adds no short arc edges (which would force tiny
    triangles). The distance is
    ``d = clip(max_i(margin - sd_i), min_dilation, cap)``, where ``sd_i`` is
    the signed distance of point ``i`` to the boundary (positive inside).
    Points still closer than ``margin / 2`` to the boundary after that (those
    farther than about ``cap`` outside, such as far Bézier control points) are
    joined to the region by thin capsules
    ``LineString(q, p).buffer(capsule_radius)``, ``q`` the nearest boundary
    point moved one radius into the region so the capsule crosses the
    outline instead of grazing it.

    Parameters
    ----------
    region : MultiPolygon
        The silhouette in canvas pixels; must not be empty.
    points : np.ndarray
        ``(P, 2)`` points (canvas pixels) that must end up inside.
    margin : float
        Wanted clearance of every point from the boundary (canvas pixels).
    min_dilation : float
        Smallest buffer distance, applied even when all points are inside.
    cap : float
        Largest buffer distance; points farther out get capsules instead.
    capsule_radius : float
        Half-width of the capsules (canvas pixels), at least ``margin``.
    arc_segments : int
        Segments per quarter circle of the capsules' round ends.

    Returns
    -------
    MultiPolygon
        Valid region containing ``region`` and every point; points are at
        least ``margin`` inside (about ``0.9 * capsule_radius`` at capsule
        ends) and never less than ``margin / 4``.

    Raises
    ------
    MeshError
        If ``region`` is empty or a point cannot be covered.
    """
    if region.is_empty:
        raise MeshError("the silhouette is empty; nothing to mesh")
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if not np.isfinite(pts).all():
        raise MeshError("a clipart point is not finite (NaN or infinity); check the SVG coordinates")
    radius = max(float(capsule_radius), float(margin))
    clearance = 0.5 * float(margin)
    need = float(margin) - _signed_distance(region, pts) if len(pts) else np.zeros(0)
    distance = float(np.clip(need.max(initial=0.0), min_dilation, cap))
    grown = region.buffer(distance, join_style="mitre", mitre_limit=MITRE_LIMIT)
    if len(pts):
        far = _signed_distance(grown, pts) < clearance
        if far.any():
            grown = _attach_capsules(grown, pts[far], radius, arc_segments)
        still = _signed_distance(grown, pts) < 0.5 * clearance
        if still.any():
            x, y = pts[np.flatnonzero(still)[0]]
            raise MeshError(f"could not grow the silhouette to cover point ({x:.2f}, {y:.2f})")
    if isinstance(grown, Polygon):
        return MultiPolygon([grown])
    if not isinstance(grown, MultiPolygon):  # pragma: no cover - unions of polygons are polygonal
        raise MeshError("dilating the silhouette did not give a polygon")
    return grown


def _signed_distance(region: Polygon | MultiPolygon, pts: np.ndarray) -> np.ndarray:
    """``(P,)`` distance of each point to ``region``'s boundary, negative outside."""
    inside = shapely.contains_xy(region, pts[:, 0], pts[:, 1])
    dist = shapely.distance(region.boundary, shapely.points(pts))
    signed: np.ndarray = np.where(inside, dist, -dist)
    return signed


def _attach_capsules(
    region: Polygon | MultiPolygon, pts: np.ndarray, radius: float, arc_segments: int
) -> Polygon | MultiPolygon:
    """Union of ``region`` with one capsule from its boundary to each point."""
    links = shapely.shortest_line(region, shapely.points(pts))  # region -> point
    coords = shapely.get_coordinates(links).reshape(-1, 2, 2)
    direction = coords[:, 1] - coords[:, 0]
    length = np.linalg.norm(direction, axis=1)
    degenerate = length < 1e-9
    # Start each capsule one radius inside the region: a capsule starting on the
    # boundary has its side corners exactly on the boundary edge, and the union
    # then keeps slivers a few 1e-8 px wide that no triangulation can mesh well.
    unit = direction / np.where(degenerate, 1.0, length)[:, None]
    coords[:, 0] -= radius * unit
    # A point that sits inside but too close to the boundary gives a zero-length
    # link; its capsule is then a disc around it.
    spines = np.where(degenerate, shapely.points(pts), shapely.linestrings(coords))
    capsules = shapely.buffer(spines, radius, quad_segs=arc_segments, cap_style="round")
    return shapely.union_all(np.concatenate([[region], capsules]))
