"""Small meshes built by hand for the tests, and mesh-quality checks."""

from __future__ import annotations

import numpy as np
import triangle

from flexiclip.mesh.barycentric_binding import barycentric_binding
from flexiclip.mesh.mesh import Mesh


def square_mesh(side: float = 8.0) -> tuple[np.ndarray, np.ndarray]:
    """The ``side``-px square at the origin as two triangles: ``(4, 2)`` vertices, ``(2, 3)`` faces."""
    return np.array([[0.0, 0.0], [side, 0.0], [side, side], [0.0, side]]), np.array([[0, 1, 2], [0, 2, 3]])


def closed_polygon(n: int) -> np.ndarray:
    """``(n, 2)`` segments ``i → i + 1`` of a closed polygon of ``n`` points (the last back to 0)."""
    return np.stack([np.arange(n), (np.arange(n) + 1) % n], axis=1)


def ellipse(n: int, rx: float, ry: float, cx: float = 128.0, cy: float = 128.0) -> np.ndarray:
    """``(n, 2)`` points on an ellipse, counter-clockwise from angle 0."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([cx + rx * np.cos(t), cy + ry * np.sin(t)], axis=1)


def ccw_triangulation(points: np.ndarray, segments: np.ndarray | None, opts: str) -> tuple[np.ndarray, np.ndarray]:
    """``triangle`` meshing of ``points`` (and ``segments``, when given) with switches ``opts``.

    Returns ``(V, 2)`` float64 vertices (the input points first, in order) and ``(F, 3)``
    int64 faces, each turned counter-clockwise (positive cross product).
    """
    data = {"vertices": points} if segments is None else {"vertices": points, "segments": segments}
    out = triangle.triangulate(data, opts)
    v, f = out["vertices"].astype(np.float64), out["triangles"].astype(np.int64)
    e1, e2 = v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]
    flip = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] < 0
    f[flip] = f[flip][:, [0, 2, 1]]
    return v, f


def keypoint_mesh(points: np.ndarray, segments: np.ndarray, keys: np.ndarray, opts: str) -> Mesh:
    """Mesh a polygon with ``triangle``; ``keys`` become vertices and keypoints/handles (one layer)."""
    v, f = ccw_triangulation(np.vstack([points, keys]), segments, opts)
    ids = np.arange(len(points), len(points) + len(keys), dtype=np.int64)
    assert np.allclose(v[ids], keys)
    return Mesh(
        vertices=v, faces=f, keypoint_ids=ids, handle_vertex=ids.copy(),
        handle_keypoint=np.arange(len(keys), dtype=np.int64), handle_offset=np.zeros((len(keys), 2)),
        face_layer=np.zeros(len(f), np.int64),
    )


def ellipse_mesh(n_boundary: int, rx: float, ry: float, rad: tuple[float, float], num_keypoints: int,
                 max_area: float, seed: int = 0) -> Mesh:
    """An ellipse on a 256 px canvas with ``num_keypoints`` random keypoints inside, as mesh vertices.

    The keypoints sit at random angles and at ``rad`` (low, high) fractions of the radii.
    """
    boundary = ellipse(n_boundary, rx, ry)
    rng = np.random.default_rng(seed)
    ang = rng.uniform(0, 2 * np.pi, num_keypoints)
    r = rng.uniform(rad[0], rad[1], num_keypoints)
    keys = np.stack([128 + rx * r * np.cos(ang), 128 + ry * r * np.sin(ang)], axis=1)
    return keypoint_mesh(boundary, closed_polygon(n_boundary), keys, f"pq30a{max_area}")


def canvas_mesh(shapes: list, size: int, quality: str) -> Mesh:
    """A triangulated ``size × size`` square (``triangle`` switches ``quality``) with the shapes' points bound."""
    box = np.array([[0, 0], [size, 0], [size, size], [0, size]], dtype=np.float64)
    t = triangle.triangulate({"vertices": box}, quality)
    v, f = t["vertices"], t["triangles"].astype(np.int64)
    face, bary = barycentric_binding(np.concatenate([s.points for s in shapes]), v, f)
    z = np.zeros(0, np.int64)
    return Mesh(v, f, z, z, z, np.zeros((0, 2)), np.zeros(len(f), np.int64), point_face=face, point_bary=bary)


def signed_areas(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``(..., V, 2)``, ``(F, 3)`` → ``(..., F)`` signed triangle areas (positive: counter-clockwise)."""
    a, b, c = v[..., f[:, 0], :], v[..., f[:, 1], :], v[..., f[:, 2], :]
    return 0.5 * ((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]))


def triangle_angles(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(F, 3)`` interior angles in degrees of each triangle (for mesh-quality checks)."""
    t = vertices[faces]
    out = []
    for i in range(3):
        u, w = t[:, (i + 1) % 3] - t[:, i], t[:, (i + 2) % 3] - t[:, i]
        cos = (u * w).sum(1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1))
        out.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    return np.stack(out, 1)


def assert_points_in_or_near_their_faces(mesh, size: int) -> None:
    """The binding's points lie in their faces, except the few that ``rebind_across_cuts`` moved
    across a cut: those lie at most ``MAX_OUTSIDE`` of the canvas outside their face."""
    from flexiclip.mesh.rebind_across_cuts import MAX_OUTSIDE

    bary = np.asarray(mesh.point_bary)
    np.testing.assert_allclose(bary.sum(1), 1.0, atol=1e-9)
    outside = bary.min(1) < -1e-6
    assert outside.mean() <= 0.02, f"{outside.sum()} of {len(bary)} points outside their faces"
    tri = np.asarray(mesh.vertices)[np.asarray(mesh.faces)[np.asarray(mesh.point_face)[outside]]]
    points = (bary[outside][:, :, None] * tri).sum(1)
    radius = np.linalg.norm(tri - tri.mean(1, keepdims=True), axis=-1).max(1)
    gap = np.linalg.norm(points - tri.mean(1), axis=1) - radius
    assert (gap <= MAX_OUTSIDE * size + 1e-9).all(), f"a point {gap.max():.1f} px outside its face"
