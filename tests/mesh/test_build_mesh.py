"""Silhouette → dilation → triangulation → binding on synthetic cliparts."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from shapely.geometry import MultiPolygon, Point, box

from tests._support.meshes import signed_areas, triangle_angles, assert_points_in_or_near_their_faces

from flexiclip.clipart.clipart import Clipart
from flexiclip.svg.shape import SvgShape
from flexiclip.errors import InputError, MeshError, RigError
from flexiclip.mesh.barycentric_binding import barycentric_binding
from flexiclip.mesh.build_mesh import FACES_PER_BOUND, MeshConfig, build_mesh
from flexiclip.mesh.dilate_to_cover import dilate_to_cover
from flexiclip.mesh.mesh import Mesh
from flexiclip.mesh.mesh_io import load_mesh_npz, save_mesh_npz
from flexiclip.mesh.silhouette_polygons import silhouette_polygons
from flexiclip.mesh.triangulate_polygons import triangulate_polygons
from flexiclip.rig.rig import Layer, Rig

SIZE = 128
SS = 4
KAPPA = 0.5522847498  # cubic Bézier circle constant


def _coverage(inside_depth: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> np.ndarray:
    """``(H, W)`` antialiased coverage from a signed depth (canvas px, > 0 inside) at texel centres."""
    c = (np.arange(SIZE * SS) + 0.5) / SS
    x, y = np.meshgrid(c, c)
    return np.clip(inside_depth(x, y) * SS + 0.5, 0.0, 1.0).astype(np.float32)


def _disk_depth(cx: float, cy: float, r: float) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    return lambda x, y: r - np.hypot(x - cx, y - cy)


def _texture(alpha: np.ndarray) -> np.ndarray:
    """Premultiplied grey RGBA ``(H, W, 4)`` with the given alpha."""
    return np.concatenate([np.repeat(0.5 * alpha[..., None], 3, axis=-1), alpha[..., None]], axis=-1)


def _circle(cx: float, cy: float, r: float) -> SvgShape:
    """A circle as four cubic Béziers (control points lie ~0.14 r outside the circle)."""
    k = KAPPA * r
    p = [
        (cx + r, cy),
        (cx + r, cy + k), (cx + k, cy + r), (cx, cy + r),
        (cx - k, cy + r), (cx - r, cy + k), (cx - r, cy),
        (cx - r, cy - k), (cx - k, cy - r), (cx, cy - r),
        (cx + k, cy - r), (cx + r, cy - k), (cx + r, cy),
    ]
    return SvgShape(np.array(p, dtype=np.float64), "MCCCCZ", {"fill": "#808080"})


def _clipart(alphas: list[np.ndarray], shapes: list[SvgShape], keypoints: list[tuple[float, float]],
             layers: list[Layer] | None = None) -> Clipart:
    kp = np.array(keypoints, dtype=np.float64)
    rig = Rig(kp, np.zeros((0, 2), np.int64), layers or [], "json")
    return Clipart("synthetic", SIZE, SS, np.stack([_texture(a) for a in alphas]), shapes, rig)


def disk() -> Clipart:
    return _clipart([_coverage(_disk_depth(64, 64, 40))], [_circle(64, 64, 40)], [(64, 64), (40, 60), (80, 90)])


def annulus() -> Clipart:
    outer, inner = _disk_depth(64, 64, 45), _disk_depth(64, 64, 20)
    alpha = _coverage(lambda x, y: np.minimum(outer(x, y), -inner(x, y)))
    return _clipart([alpha], [_circle(64, 64, 45), _circle(64, 64, 20)], [(64, 24), (64, 104), (30, 64)])


def two_blobs() -> Clipart:
    a, b = _disk_depth(35, 64, 22), _disk_depth(98, 60, 18)
    alpha = _coverage(lambda x, y: np.maximum(a(x, y), b(x, y)))
    return _clipart([alpha], [_circle(35, 64, 22), _circle(98, 60, 18)], [(35, 64), (30, 70)])


def two_layers() -> Clipart:
    body = _coverage(_disk_depth(55, 64, 35))
    arm = _coverage(lambda x, y: np.minimum(np.minimum(x - 70, 115 - x), np.minimum(y - 56, 72 - y)))
    arm_shape = SvgShape(np.array([[70, 56], [115, 56], [115, 72], [70, 72]], float), "MLLLZ", {"fill": "#000"})
    layers = [Layer("body", [0], [0, 1]), Layer("arm", [1], [1, 2])]
    return _clipart([body, arm], [_circle(55, 64, 35), arm_shape], [(55, 64), (80, 64), (110, 64)], layers)


CASES = {"disk": disk, "annulus": annulus, "two_blobs": two_blobs, "two_layers": two_layers}


@pytest.fixture(scope="module")
def built() -> dict[str, tuple[Clipart, Mesh]]:
    out = {}
    for name, make in CASES.items():
        c = make()
        out[name] = (c, build_mesh(c))
    return out




def _points(c: Clipart) -> np.ndarray:
    return np.concatenate([s.points for s in c.shapes])


@pytest.mark.parametrize("name", list(CASES))
def test_keypoints_are_exact_vertices_and_handles(built, name: str) -> None:
    c, m = built[name]
    assert np.array_equal(m.vertices[m.keypoint_ids], c.rig.keypoints)
    # at rest every handle target is exactly its vertex (offsets are vertex - keypoint)
    np.testing.assert_allclose(m.handle_targets(c.rig.keypoints), m.vertices[m.handle_vertex], atol=1e-12)
    assert set(m.handle_keypoint.tolist()) <= set(range(c.rig.num_keypoints))


@pytest.mark.parametrize("name", list(CASES))
def test_faces_oriented_non_degenerate_no_unused_vertices(built, name: str) -> None:
    _, m = built[name]
    assert m.faces.dtype == np.int64 and m.vertices.dtype == np.float64
    assert (signed_areas(m.vertices, m.faces) > 1e-8).all()
    assert np.array_equal(np.unique(m.faces), np.arange(m.num_vertices))
    assert len(np.unique(np.sort(m.faces, axis=1), axis=0)) == m.num_faces


@pytest.mark.parametrize("name", list(CASES))
def test_every_connected_vertex_set_has_a_handle(built, name: str) -> None:
    _, m = built[name]
    e = np.concatenate([m.faces[:, [0, 1]], m.faces[:, [1, 2]], m.faces[:, [2, 0]]])
    graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(m.num_vertices,) * 2)
    n, label = connected_components(graph, directed=False)
    assert set(label[m.handle_vertex].tolist()) == set(range(n))


@pytest.mark.parametrize("name", list(CASES))
def test_binding_reproduces_svg_points(built, name: str) -> None:
    c, m = built[name]
    pts = _points(c)
    assert m.point_face.shape == (len(pts),) and m.point_bary.shape == (len(pts), 3)
    np.testing.assert_allclose(m.bound_points(m.vertices), pts, atol=1e-9, rtol=0)
    assert_points_in_or_near_their_faces(m, c.size)
    np.testing.assert_allclose(m.point_bary.sum(1), 1.0, atol=1e-12)


@pytest.mark.parametrize("min_angle", [20.0, 30.0])
@pytest.mark.parametrize("name", ["disk", "annulus"])
def test_min_angle_respected(name: str, min_angle: float) -> None:
    c = CASES[name]()
    m = build_mesh(c, MeshConfig(min_angle=min_angle))
    assert triangle_angles(m.vertices, m.faces).min() >= min_angle - 1e-6
    assert np.array_equal(m.vertices[m.keypoint_ids], c.rig.keypoints)


@pytest.mark.parametrize("name", list(CASES))
def test_mesh_covers_the_silhouette(built, name: str) -> None:
    c, m = built[name]
    areas = signed_areas(m.vertices, m.faces)
    for li in range(len(c.textures)):
        alpha = c.textures[li, ..., 3]
        sil = silhouette_polygons(alpha, SS)
        assert areas[m.face_layer == li].sum() >= sil.area
        # every texel centre that is at least half covered lies in a face of its layer
        rows, cols = np.nonzero(alpha >= 0.5)
        centres = np.stack([(cols + 0.5) / SS, (rows + 0.5) / SS], 1)[::7]
        barycentric_binding(centres, m.vertices, m.faces, np.flatnonzero(m.face_layer == li))


def test_hole_stays_empty(built) -> None:
    _, m = built["annulus"]
    with pytest.raises(MeshError):
        barycentric_binding(np.array([[64.0, 64.0]]), m.vertices, m.faces)
    # the hole (radius 20) shrinks by at most the dilation cap: the outer circle's
    # control points lie 6 px outside, so this clipart is dilated by the full cap
    r = np.linalg.norm(m.vertices - 64.0, axis=1)
    assert r.min() > 20.0 - MeshConfig().dilation_cap - 1.0


def test_every_component_is_meshed_and_anchored(built) -> None:
    c, m = built["two_blobs"]
    face, _ = barycentric_binding(np.array([[35.0, 64.0], [98.0, 60.0]]), m.vertices, m.faces)
    assert len(set(face.tolist())) == 2
    # the right blob has no keypoint: one handle, following the nearer keypoint rigidly
    right = m.vertices[m.handle_vertex][:, 0] > 70
    assert right.sum() == 1
    h = np.flatnonzero(right)[0]
    assert m.handle_keypoint[h] == 0 and np.linalg.norm(m.handle_offset[h]) > 30


def test_far_control_points_are_covered_by_capsules() -> None:
    base = build_mesh(disk())
    c = disk()
    c.shapes[0].points[1] = [64 + 40 + 20, 64 + 10]  # a control point ~20 px outside the disk
    m = build_mesh(c)
    np.testing.assert_allclose(m.bound_points(m.vertices), _points(c), atol=1e-9, rtol=0)
    # the point adds one thin capsule (radius 1, length < 21 px), not a 20 px dilation
    extra = signed_areas(m.vertices, m.faces).sum() - signed_areas(base.vertices, base.faces).sum()
    r = MeshConfig().capsule_radius
    assert 0 < extra < 2 * r * 21 + np.pi * r**2


def test_layers(built) -> None:
    c, m = built["two_layers"]
    assert m.layer_names == ["body", "arm"]
    assert set(np.unique(m.face_layer).tolist()) == {0, 1}
    layer_of_vertex = np.full(m.num_vertices, -1)
    for li in (0, 1):
        layer_of_vertex[m.faces[m.face_layer == li].ravel()] = li
    assert (layer_of_vertex[m.faces] == m.face_layer[:, None]).all()  # disjoint vertex sets
    # the shared keypoint 1 has a zero-offset handle in each layer; keypoint_ids is the first copy
    shared = m.handle_vertex[m.handle_keypoint == 1]
    assert sorted(layer_of_vertex[shared].tolist()) == [0, 1]
    assert layer_of_vertex[m.keypoint_ids[1]] == 0
    np.testing.assert_array_equal(m.vertices[shared], np.repeat(c.rig.keypoints[[1]], 2, 0))
    # each shape binds to faces of its own layer
    n0 = len(c.shapes[0].points)
    assert (m.face_layer[m.point_face[:n0]] == 0).all() and (m.face_layer[m.point_face[n0:]] == 1).all()


def test_max_area_controls_face_count() -> None:
    c = disk()
    c.shapes = []  # no far control points: the face count is governed by the area bound
    coarse = build_mesh(c, MeshConfig(max_area=40.0))
    fine = build_mesh(c, MeshConfig(max_area=10.0))
    for m, bound in ((coarse, 40.0), (fine, 10.0)):
        assert signed_areas(m.vertices, m.faces).max() <= bound * (1 + 1e-9)
    assert 3.0 < fine.num_faces / coarse.num_faces < 5.0  # ~4x fewer area per face
    # the default bound scales with size², so face counts are resolution independent
    assert MeshConfig().area_bound(512) == pytest.approx(4 * MeshConfig().area_bound(256))


def test_keypoint_off_the_drawing_is_a_rig_error() -> None:
    c = disk()
    c.rig.keypoints[2] = [120.0, 5.0]
    with pytest.raises(RigError, match=r"keypoint 2 at \(120\.0, 5\.0\) lies outside the drawing") as err:
        build_mesh(c)
    assert "\n" not in str(err.value)


def test_keypoint_just_off_the_edge_is_meshed() -> None:
    c = disk()
    c.rig.keypoints[2] = [64 + 40 + 3, 64]  # 3 px outside: within the limit, covered by dilation
    m = build_mesh(c)
    assert np.array_equal(m.vertices[m.keypoint_ids], c.rig.keypoints)


def test_empty_drawing_is_a_mesh_error() -> None:
    c = _clipart([np.zeros((SIZE * SS, SIZE * SS), np.float32)], [], [(64, 64)])
    with pytest.raises(MeshError, match="no visible pixels"):
        build_mesh(c)


def test_save_load_round_trip(built, tmp_path: Path) -> None:
    _, m = built["two_layers"]
    path = tmp_path / "mesh.npz"
    save_mesh_npz(m, path)
    with np.load(path, allow_pickle=False) as data:
        assert {"vertices", "faces", "keypoint_ids", "layer_names", "point_bary"} <= set(data.files)
    back = load_mesh_npz(path)
    for key in ("vertices", "faces", "keypoint_ids", "handle_vertex", "handle_keypoint", "handle_offset",
                "face_layer", "point_face", "point_bary"):
        a, b = getattr(m, key), getattr(back, key)
        assert a.dtype == b.dtype and np.array_equal(a, b), key
    assert back.layer_names == m.layer_names


@pytest.mark.parametrize(
    "cut",
    [(5.0, 10.0, 15.0, 10.0 + 1e-7), (-1.0, 10.0, 15.0, 10.0 + 1e-7), (5.0, 10.0, 15.0, 10.0 + 3e-3)],
    ids=["slit-hole", "slit-notch", "narrow-hole"],
)
def test_hairline_gaps_mesh_without_degenerate_faces(cut: tuple[float, float, float, float]) -> None:
    region = MultiPolygon([box(0, 0, 20, 20).difference(box(*cut))])
    v, f, comp, ids = triangulate_polygons(region, np.array([[10.0, 15.0]]), 20.0, 5.0)
    assert (signed_areas(v, f) > 1e-8).all() and (comp == 0).all()
    assert np.array_equal(v[ids], [[10.0, 15.0]])
    assert abs(signed_areas(v, f).sum() - region.area) < 0.1


@pytest.mark.parametrize(
    "option", [{"alpha_threshold": 1.5}, {"min_angle": 40.0}, {"max_area": -1.0}, {"dilation_margin": 0.0}]
)
def test_bad_options_are_mesh_errors(option: dict[str, float]) -> None:
    with pytest.raises(MeshError) as err:
        build_mesh(disk(), MeshConfig(**option))
    assert next(iter(option)) in str(err.value) and "\n" not in str(err.value)


def test_load_rejects_bad_files(tmp_path: Path) -> None:
    bad = tmp_path / "mesh.npz"
    bad.write_bytes(b"not a zip archive")
    with pytest.raises(InputError, match="not a readable .npz"):
        load_mesh_npz(bad)
    np.savez(bad, vertices=np.zeros((3, 2)))
    with pytest.raises(InputError, match="lacks the keys"):
        load_mesh_npz(bad)
    with pytest.raises(InputError, match="does not exist"):
        load_mesh_npz(tmp_path / "missing.npz")


def test_dilate_to_cover_grows_just_enough() -> None:
    region = MultiPolygon([box(10, 10, 50, 50)])
    inside_near_edge = [30.0, 10.1]  # needs 0.4 px more
    just_outside = [51.0, 30.0]  # needs 1.5 px
    far = [30.0, 70.0]  # 20 px out: capsule
    pts = np.array([inside_near_edge, just_outside, far, [30.0, 30.0]])
    grown = dilate_to_cover(region, pts, margin=0.5, min_dilation=0.25, cap=1.5, capsule_radius=1.0)
    assert grown.is_valid and grown.contains(region)
    sd = np.array([grown.boundary.distance(Point(p)) for p in pts])
    assert all(grown.contains(Point(p)) for p in pts) and sd.min() >= 0.5 * 0.9
    # uniform growth by 1.5 (= 1 px outside + 0.5 margin) plus one capsule of radius 1
    assert grown.buffer(-1e-6).intersects(Point(40.0, 51.45)) and not grown.intersects(Point(40.0, 51.6))
    assert grown.area < box(8.5, 8.5, 51.5, 51.5).area + 2 * 1.0 * 19 + np.pi + 1
    # with no room to grow, a point too close to the edge gets a disc around it
    tight = dilate_to_cover(region, np.array([inside_near_edge]), margin=0.5, min_dilation=0.01, cap=0.01)
    assert tight.boundary.distance(Point(*inside_near_edge)) >= 0.9


def test_face_budget_caps_large_silhouettes_and_leaves_small_drawings_alone() -> None:
    big = disk()
    big.shapes = []  # no far control points: the face count is governed by the area bound
    dense = build_mesh(big, MeshConfig(face_budget=None))
    capped = build_mesh(big, MeshConfig(face_budget=400))
    assert dense.num_faces > 3 * 400
    assert 0.7 * 400 < capped.num_faces < 1.4 * 400
    small = _clipart([_coverage(_disk_depth(64, 64, 15))], [], [(64, 64), (60, 70)])
    as_before = build_mesh(small, MeshConfig(face_budget=None)).num_faces
    assert build_mesh(small, MeshConfig(face_budget=400)).num_faces == as_before
    cfg = MeshConfig(face_budget=800)
    assert cfg.area_bound(512, 1e3) == cfg.area_bound(512)  # under the budget: the default bound
    assert cfg.area_bound(512, 1e5) == pytest.approx(FACES_PER_BOUND * 1e5 / 1600)  # budget ∝ size above 256
    assert cfg.area_bound(128, 1e4) == pytest.approx(FACES_PER_BOUND * 1e4 / 800)
    with pytest.raises(MeshError, match="face_budget"):
        MeshConfig(face_budget=0).validate()
