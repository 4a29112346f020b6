"""Silhouette of a coverage map as shapely polygons in canvas pixels."""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import LinearRing, MultiPolygon, Polygon
from skimage.measure import find_contours


def silhouette_polygons(
    alpha: np.ndarray,
    supersample: int,
    threshold: float = 0.05,
    simplify_tolerance: float = 0.5,
    min_area: float = 0.25,
    max_vertices: int = 2000,
) -> MultiPolygon:
    """Polygons (with holes) of the pixels whose coverage exceeds ``threshold``.

    The iso-line ``alpha == threshold`` is traced with sub-texel accuracy
    (marching squares), so antialiased edges are included when the threshold
    is low. Every connected component becomes a polygon and every enclosed
    background region a hole; islands inside holes are polygons of their own.
    Boundaries are simplified (Douglas-Peucker, topology preserving); when the
    result still has more than ``max_vertices`` vertices the tolerance is
    doubled until it has fewer.

    Parameters
    ----------
    alpha : np.ndarray
        ``(H, W)`` coverage in [0, 1] at texture resolution (``H = size * supersample``).
    supersample : int
        Texels per canvas pixel; texel ``(r, c)`` has its centre at canvas
        ``((c + 0.5) / supersample, (r + 0.5) / supersample)``.
    threshold : float
        Coverage level of the outline, in (0, 1).
    simplify_tolerance : float
        Largest distance (canvas pixels) the simplified outline may move.
    min_area : float
        Components and holes smaller than this (canvas pixels²) are dropped
        as noise.
    max_vertices : int
        Upper bound on the total number of outline vertices.

    Returns
    -------
    MultiPolygon
        Valid, in canvas pixels (x right, y down); empty when nothing exceeds
        the threshold.
    """
    alpha = np.asarray(alpha, dtype=np.float64)
    if alpha.ndim != 2:
        raise ValueError(f"alpha must be (H, W), got shape {alpha.shape}")
    if not 0.0 < threshold < 1.0:
        raise ValueError(f"threshold must be in (0, 1), got {threshold}")
    scale = 1.0 / float(supersample)
    padded = np.pad(alpha, 1, mode="constant", constant_values=0.0)
    # 'high': rings wind counter-clockwise (in row/col axes) around covered regions,
    # clockwise around holes, so the sign of the shoelace area classifies them.
    contours = find_contours(padded, level=threshold, fully_connected="high", positive_orientation="high")
    min_texel_area = min_area / scale**2
    shells: list[tuple[float, np.ndarray]] = []
    holes: list[tuple[float, np.ndarray]] = []
    for contour in contours:
        if len(contour) < 4:
            continue
        rows, cols = contour[:, 0], contour[:, 1]
        signed = 0.5 * float(np.dot(rows, np.roll(cols, -1)) - np.dot(cols, np.roll(rows, -1)))
        if abs(signed) < min_texel_area:
            continue
        xy = np.stack([(cols - 0.5) * scale, (rows - 0.5) * scale], axis=1)  # padded index -> canvas
        (shells if signed > 0 else holes).append((abs(signed), xy))
    if not shells:
        return MultiPolygon()
    polygons = _assemble(shells, holes)
    tolerance = float(simplify_tolerance)
    while True:
        simplified = _simplify(polygons, tolerance)
        if _vertex_count(simplified) <= max_vertices or tolerance > 64.0:
            return simplified
        tolerance *= 2.0


def _assemble(shells: list[tuple[float, np.ndarray]], holes: list[tuple[float, np.ndarray]]) -> list[Polygon]:
    """Give each hole to the smallest shell that contains it."""
    shells = sorted(shells, key=lambda s: s[0])
    shell_polys = [Polygon(xy) for _, xy in shells]
    for poly in shell_polys:
        shapely.prepare(poly)
    members: list[list[np.ndarray]] = [[] for _ in shells]
    for area, xy in holes:
        probe = xy[0]
        for k, (shell_area, _) in enumerate(shells):
            if shell_area > area and shapely.contains_xy(shell_polys[k], probe[0], probe[1]):
                members[k].append(xy)
                break
    return [Polygon(xy, [LinearRing(h) for h in hs]) for (_, xy), hs in zip(shells, members)]


def _simplify(polygons: list[Polygon], tolerance: float) -> MultiPolygon:
    """Simplify each polygon, repair it and merge everything into one valid MultiPolygon."""
    parts = [shapely.make_valid(p.simplify(tolerance, preserve_topology=True)) for p in polygons]
    merged = shapely.union_all(parts)
    return _as_multipolygon(merged)


def _as_multipolygon(geometry: shapely.Geometry) -> MultiPolygon:
    """Keep the areal parts of ``geometry`` as a MultiPolygon."""
    if isinstance(geometry, Polygon):
        return MultiPolygon([geometry]) if not geometry.is_empty else MultiPolygon()
    if isinstance(geometry, MultiPolygon):
        return geometry
    polys: list[Polygon] = []
    for part in getattr(geometry, "geoms", []):
        if isinstance(part, Polygon) and not part.is_empty:
            polys.append(part)
        elif isinstance(part, MultiPolygon):
            polys.extend(part.geoms)
    return MultiPolygon(polys)


def _vertex_count(region: MultiPolygon) -> int:
    """Total number of ring vertices (closing duplicates excluded)."""
    return sum(
        len(p.exterior.coords) - 1 + sum(len(r.coords) - 1 for r in p.interiors) for p in region.geoms
    )
