"""drop_close_ring_vertices: crowded outline points merge, the shape and its fixed points stay."""

from __future__ import annotations

import numpy as np
from shapely.geometry import MultiPolygon, Point, Polygon

from flexiclip.mesh.drop_close_ring_vertices import drop_close_ring_vertices
from flexiclip.mesh.triangulate_polygons import triangulate_polygons


def _crowded_square() -> Polygon:
    """A 10 × 10 square whose top edge carries a zigzag cluster of points 0.01 px apart."""
    top = [(5.0 + 0.01 * k, -0.005 * (k % 2)) for k in range(6)]
    return Polygon([(0.0, 0.0), *top, (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)])


def test_close_vertices_merge_and_the_area_is_kept() -> None:
    poly = _crowded_square()
    out = drop_close_ring_vertices(poly, 0.3)
    xy = np.asarray(out.exterior.coords)[:-1]
    gaps = np.linalg.norm(np.diff(np.vstack([xy, xy[:1]]), axis=0), axis=1)
    assert gaps.min() >= 0.3
    assert len(xy) < len(poly.exterior.coords) - 1
    assert abs(out.area - poly.area) < 0.02  # the cluster was a wiggle of a straight edge


def test_nothing_changes_without_crowding_or_spacing() -> None:
    poly = Polygon([(0, 0), (4, 0), (4, 4), (0, 4)])
    assert drop_close_ring_vertices(poly, 0.3) is poly
    crowded = _crowded_square()
    assert drop_close_ring_vertices(crowded, 0.0) is crowded


def test_a_fixed_point_near_the_outline_stays_inside() -> None:
    poly = _crowded_square()
    fixed = np.array([[5.02, 0.05]])  # just inside, next to the cluster
    out = drop_close_ring_vertices(poly, 0.3, fixed)
    assert out.contains(Point(5.02, 0.05))
    xy = np.asarray(out.exterior.coords)[:-1]
    assert np.linalg.norm(xy - fixed, axis=1).min() >= 0.3 or out is poly


def test_the_mesh_of_a_crowded_outline_has_no_tiny_faces() -> None:
    poly = _crowded_square()
    region = MultiPolygon([poly])
    areas = []
    for spacing in (0.0, 0.3):
        v, f, _, _ = triangulate_polygons(region, np.array([[3.0, 5.0]]), 20.0, 4.0, min_spacing=spacing)
        e1, e2 = v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]
        areas.append(0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).min())
    assert areas[0] < 1e-3  # Triangle keeps every input point: the cluster makes slivers
    assert areas[1] > 0.02
