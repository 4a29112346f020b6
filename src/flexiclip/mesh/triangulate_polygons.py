"""Quality triangulation of polygons with holes and fixed interior vertices."""

from __future__ import annotations

import numpy as np
import shapely
import triangle
from scipy.spatial import cKDTree
from shapely.geometry import MultiPolygon, Polygon

from flexiclip.errors import MeshError
from flexiclip.mesh.drop_close_ring_vertices import drop_close_ring_vertices

#: Faces whose area is not above this (canvas pixels²) count as degenerate.
DEGENERATE_AREA = 1e-8
#: Outline vertices closer than this (canvas pixels) to their neighbours' chord are dropped.
FEATURE_SIZE = 1e-3


def stack_meshes(parts: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One mesh from several: vertices concatenated, faces renumbered.

    Parameters
    ----------
    parts : list of (np.ndarray, np.ndarray)
        ``(V_k, 2)`` vertices and ``(F_k, 3)`` int64 faces of each part (at least one).

    Returns
    -------
    vertices : np.ndarray
        ``(ΣV_k, 2)``, the parts' vertices in order.
    faces : np.ndarray
        ``(ΣF_k, 3)`` int64, each part's faces offset by the vertices before it.
    face_part : np.ndarray
        ``(ΣF_k,)`` int64, the part of every face.
    """
    offsets = np.cumsum([0] + [len(verts) for verts, _ in parts[:-1]])
    vertices = np.concatenate([verts for verts, _ in parts])
    faces = np.concatenate([tris + offset for (_, tris), offset in zip(parts, offsets)])
    face_part = np.concatenate([np.full(len(tris), k, dtype=np.int64) for k, (_, tris) in enumerate(parts)])
    return vertices, faces, face_part


def triangulate_polygons(
    region: MultiPolygon,
    fixed_points: np.ndarray,
    min_angle: float = 20.0,
    max_area: float | None = None,
    max_steiner: int | None = 100_000,
    min_spacing: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Constrained quality Delaunay triangulation of each polygon of ``region``.

    Every polygon is meshed on its own with Triangle (switches ``p`` for the
    outline and holes as segments, ``q`` for the minimum angle, ``a`` for the
    maximum area, optionally ``S`` to bound the Steiner points). Each fixed
    point is an input vertex of the polygon containing it, so it appears
    exactly (bit for bit) as a mesh vertex. Outline vertices within
    ``FEATURE_SIZE`` of their neighbours' chord are dropped first; if a
    polygon still meshes with a degenerate triangle (a gap narrower than
    Triangle can resolve), gaps narrower than ``10 * FEATURE_SIZE`` are closed
    and it is meshed once more.

    Parameters
    ----------
    region : MultiPolygon
        Valid polygons in canvas pixels; convex corners should not be sharper
        than ``min_angle`` (Triangle cannot improve angles between input segments).
    fixed_points : np.ndarray
        ``(K, 2)`` points that must become vertices; each must lie strictly
        inside ``region``.
    min_angle : float
        Smallest triangle angle in degrees, in (0, 34].
    max_area : float, optional
        Largest triangle area in canvas pixels²; unbounded when ``None``.
    max_steiner : int, optional
        Largest number of Steiner points Triangle may add per polygon; it keeps
        pathological input (near-touching outlines) from exhausting memory.
        ``None`` means unbounded.
    min_spacing : float
        Outline vertices closer than this (canvas pixels) to the previous kept one,
        or to a fixed point, are dropped first
        (:func:`~flexiclip.mesh.drop_close_ring_vertices.drop_close_ring_vertices`):
        each such pair would become a cluster of tiny faces. ``0`` keeps them all.

    Returns
    -------
    vertices : np.ndarray
        ``(V, 2)`` float64, every vertex used by a face.
    faces : np.ndarray
        ``(F, 3)`` int64 with positive signed area ``cross(b - a, c - a) > 0``.
    face_component : np.ndarray
        ``(F,)`` int64, index of the polygon (in ``region.geoms`` order) each face meshes.
    fixed_ids : np.ndarray
        ``(K,)`` int64, vertex equal to each fixed point (coincident fixed
        points share one vertex).

    Raises
    ------
    MeshError
        If the region is empty, a fixed point lies outside it, or Triangle
        gives no or degenerate triangles.
    """
    if not 0.0 < min_angle <= 34.0:
        raise MeshError(f"minimum triangle angle must be in (0, 34] degrees, got {min_angle}")
    if max_area is not None and not max_area > 0.0:
        raise MeshError(f"maximum triangle area must be positive, got {max_area}")
    polygons = [p for p in region.geoms if not p.is_empty]
    if not polygons:
        raise MeshError("the silhouette is empty; nothing to mesh")
    fixed = np.asarray(fixed_points, dtype=np.float64).reshape(-1, 2)
    owner = np.full(len(fixed), -1, dtype=np.int64)
    for k, poly in enumerate(polygons):
        hit = (owner < 0) & shapely.contains_xy(poly, fixed[:, 0], fixed[:, 1])
        owner[hit] = k
    if (owner < 0).any():
        x, y = fixed[np.flatnonzero(owner < 0)[0]]
        raise MeshError(f"point ({x:.2f}, {y:.2f}) that must be a mesh vertex lies outside the silhouette")
    opts = f"pq{min_angle:.6g}"
    if max_area is not None:
        opts += f"a{max_area:.6g}"
    if max_steiner is not None:
        opts += f"S{int(max_steiner)}"

    parts: list[tuple[np.ndarray, np.ndarray]] = []
    for k, poly in enumerate(polygons):
        own = fixed[owner == k]
        simple = drop_close_ring_vertices(poly.simplify(FEATURE_SIZE, preserve_topology=True), min_spacing, own)
        verts, faces = _triangulate_one(simple, own, opts)
        if _min_area(verts, faces) <= DEGENERATE_AREA:
            # Near-touching rings or near-duplicate vertices: close gaps narrower
            # than a few FEATURE_SIZE and try once more.
            closed = poly.buffer(5 * FEATURE_SIZE).buffer(-5 * FEATURE_SIZE).simplify(10 * FEATURE_SIZE)
            if not isinstance(closed, Polygon) or not shapely.contains_xy(closed, *fixed[owner == k].T).all():
                raise MeshError("the silhouette has features too thin to mesh; try a larger simplify tolerance")
            verts, faces = _triangulate_one(closed, fixed[owner == k], opts)
            if _min_area(verts, faces) <= DEGENERATE_AREA:
                raise MeshError("triangulation produced a degenerate triangle; try a larger simplify tolerance")
        parts.append((verts, faces))
    vertices, faces, component = stack_meshes(parts)
    dist, fixed_ids = cKDTree(vertices).query(fixed, k=1) if len(fixed) else (np.zeros(0), np.zeros(0, np.int64))
    if len(fixed) and not np.all(dist == 0.0):
        raise MeshError("a keypoint did not become a mesh vertex; move it away from the outline")
    return vertices, faces, component, np.asarray(fixed_ids, dtype=np.int64)


def _triangulate_one(poly: Polygon, fixed: np.ndarray, opts: str) -> tuple[np.ndarray, np.ndarray]:
    """Mesh one polygon; returns used vertices ``(V, 2)`` and oriented faces ``(F, 3)``."""
    rings = [poly.exterior, *poly.interiors]
    coords: list[np.ndarray] = [fixed]
    segments: list[np.ndarray] = []
    start = len(fixed)
    for ring in rings:
        xy = np.asarray(ring.coords, dtype=np.float64)[:-1]
        n = len(xy)
        idx = start + np.arange(n)
        segments.append(np.stack([idx, np.roll(idx, -1)], axis=1))
        coords.append(xy)
        start += n
    data: dict[str, np.ndarray] = {
        "vertices": np.concatenate(coords),
        "segments": np.concatenate(segments).astype(np.int32),
    }
    if poly.interiors:
        data["holes"] = np.array(
            [Polygon(r).representative_point().coords[0] for r in poly.interiors], dtype=np.float64
        )
    out = triangle.triangulate(data, opts)
    if "triangles" not in out or len(out["triangles"]) == 0:
        raise MeshError("triangulating the silhouette gave no triangles; the drawing may be too thin")
    verts = np.asarray(out["vertices"], dtype=np.float64)
    faces = np.asarray(out["triangles"], dtype=np.int64)
    used, faces = np.unique(faces, return_inverse=True)
    verts, faces = verts[used], faces.reshape(-1, 3)
    a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    faces[cross < 0] = faces[cross < 0][:, [0, 2, 1]]
    return verts, faces


def _min_area(verts: np.ndarray, faces: np.ndarray) -> float:
    """Smallest unsigned face area."""
    a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    return float(0.5 * np.abs(cross).min())
