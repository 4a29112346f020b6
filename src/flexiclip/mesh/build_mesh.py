"""The rest mesh of a clipart: silhouette → dilation → triangulation → binding."""

from __future__ import annotations

import logging
import time

import numpy as np
import shapely
from shapely.geometry import MultiPolygon

from flexiclip.clipart.clipart import Clipart
from flexiclip.errors import MeshError, RigError
from flexiclip.mesh.cut_contacts import cut_contacts, face_components
from flexiclip.mesh.tip_handles import tip_handles
from flexiclip.rig.body_labels import body_of
from flexiclip.mesh.barycentric_binding import barycentric_binding
from flexiclip.mesh.rebind_across_cuts import rebind_across_cuts
from flexiclip.mesh.fit_area_bound import fit_area_bound
from flexiclip.mesh.dilate_to_cover import dilate_to_cover
from flexiclip.mesh.mesh import Mesh
from flexiclip.mesh.mesh_config import FACES_PER_BOUND, MeshConfig
from flexiclip.mesh.silhouette_polygons import silhouette_polygons
from flexiclip.mesh.triangulate_polygons import stack_meshes, triangulate_polygons
from flexiclip.rig.rig import Layer

__all__ = ["FACES_PER_BOUND", "MeshConfig", "build_mesh"]  # the options re-exported from mesh_config

logger = logging.getLogger(__name__)


def build_mesh(clipart: Clipart, config: MeshConfig | None = None) -> Mesh:
    """Triangulate the clipart's dilated silhouette, layer by layer, and bind its points.

    Each layer is meshed from its own texture's alpha: the silhouette polygons
    (all components, holes kept) are grown just enough to contain the layer's
    SVG anchor/control points and keypoints, then triangulated with every
    keypoint as an exact vertex. Layers are concatenated into one vertex set;
    a keypoint shared by layers has a vertex in each, and each copy is a
    handle with zero offset. A component without keypoints gets one handle:
    its vertex closest to a keypoint, following that keypoint rigidly. Each
    shape's points are bound (barycentrically) to faces of its own layer.

    Parameters
    ----------
    clipart : Clipart
        ``textures`` ``(L, H, W, 4)``, ``shapes`` and ``rig`` in canvas pixels.
    config : MeshConfig, optional
        Meshing options; defaults when ``None``.

    Returns
    -------
    Mesh
        With ``keypoint_ids`` ``(M,)``, handles, ``face_layer`` ``(F,)`` and the
        point binding ``point_face`` ``(P,)`` / ``point_bary`` ``(P, 3)`` over all
        shapes' points in order.

    Raises
    ------
    RigError
        If the rig has no keypoints, a keypoint lies outside the drawing, a
        layer names a shape or keypoint that does not exist, or layers and
        textures disagree.
    MeshError
        If an option is out of range, a layer has no visible pixels or it
        cannot be meshed.
    """
    cfg = config if config is not None else MeshConfig()
    cfg.validate()
    start = time.perf_counter()
    rig = clipart.rig
    keypoints = np.asarray(rig.keypoints, dtype=np.float64).reshape(-1, 2)
    num_kp = len(keypoints)
    if num_kp == 0:
        raise RigError("the rig has no keypoints; give at least one keypoint to animate the clipart")
    if not np.isfinite(keypoints).all():
        raise RigError("a keypoint position is not finite; check the keypoint file")
    layers, alphas = _layers_and_alphas(clipart)
    shape_layer = _shape_layers(layers, len(clipart.shapes))

    silhouettes: list[MultiPolygon] = []
    for layer, alpha in zip(layers, alphas):
        sil = silhouette_polygons(
            alpha,
            clipart.supersample,
            threshold=cfg.alpha_threshold,
            simplify_tolerance=cfg.simplify_tolerance,
            min_area=cfg.min_region_area,
            max_vertices=cfg.max_boundary_vertices,
        )
        if sil.is_empty:
            what = "the clipart" if len(layers) == 1 else f"layer {layer.name!r}"
            raise MeshError(f"{what} has no visible pixels (alpha > {cfg.alpha_threshold}); nothing to mesh")
        silhouettes.append(sil)
    layer_keypoints = _keypoint_layers(layers, silhouettes, keypoints, cfg.keypoint_limit)
    shape_points = [np.asarray(s.points, dtype=np.float64).reshape(-1, 2) for s in clipart.shapes]
    point_layer = np.concatenate(
        [np.full(len(p), shape_layer[k], np.int64) for k, p in enumerate(shape_points)] or [np.zeros(0, np.int64)]
    )
    all_points = np.concatenate(shape_points or [np.zeros((0, 2))])
    regions = [dilate_to_cover(sil, np.concatenate([all_points[point_layer == li], keypoints[layer_keypoints[li]]]),
                               margin=cfg.dilation_margin, min_dilation=cfg.min_dilation, cap=cfg.dilation_cap,
                               capsule_radius=cfg.capsule_radius) for li, sil in enumerate(silhouettes)]
    area_bound = cfg.area_bound(clipart.size, sum(float(sil.area) for sil in silhouettes))
    budget = cfg.budget_faces(clipart.size, area_bound)
    # the trial triangulation, kept for the bound it was made at
    trial: dict[float, list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]] = {}
    if budget is not None:  # the budget sets the density: a trial triangulation holds the count to it
        def count(bound: float) -> int:
            trial[bound] = [_triangulate(region, keypoints[kp], bound, cfg) for region, kp in zip(regions,
                                                                                                 layer_keypoints)]
            return sum(len(t[1]) for t in trial[bound])

        area_bound = fit_area_bound(count, area_bound, budget)
    layer_meshes = trial.get(area_bound) or [_triangulate(region, keypoints[kp], area_bound, cfg)
                                             for region, kp in zip(regions, layer_keypoints)]

    parts: list[tuple[np.ndarray, np.ndarray]] = []
    handle_vertex: list[int] = []
    handle_keypoint: list[int] = []
    handle_offset: list[np.ndarray] = []
    handle_parent: list[tuple[int, int]] = []
    tips = _part_tips(clipart) if cfg.tip_handles else []
    keypoint_ids = np.full(num_kp, -1, dtype=np.int64)
    offset = 0
    for li, (verts, tris, component, fixed_ids) in enumerate(layer_meshes):
        kp_idx = layer_keypoints[li]
        if cfg.cut_contacts and len(kp_idx) > 2:
            verts, tris = _cut_layer(verts, tris, fixed_ids, keypoints, clipart.rig.edges, kp_idx)
            component = face_components(tris, len(verts))
        for kp, vid in zip(kp_idx, fixed_ids):
            handle_vertex.append(offset + int(vid))
            handle_keypoint.append(int(kp))
            handle_offset.append(np.zeros(2))
            handle_parent.append((-1, -1))
            if keypoint_ids[kp] < 0:
                keypoint_ids[kp] = offset + int(vid)
        anchors = kp_idx if len(kp_idx) else np.arange(num_kp)
        for vid, kp in _free_component_handles(verts, tris, component, fixed_ids, keypoints, anchors):
            handle_vertex.append(offset + vid)
            handle_keypoint.append(kp)
            handle_offset.append(verts[vid] - keypoints[kp])
            handle_parent.append((-1, -1))
        in_layer = set(int(k) for k in kp_idx)
        taken = set(int(v) for v in fixed_ids)
        layer_tips = [(k, par) for k, par in tips if k in in_layer and set(par) <= in_layer]
        for vid, kp, pair in tip_handles(verts, keypoints, clipart.rig.edges, layer_tips):
            if vid in taken:
                continue
            taken.add(vid)
            handle_vertex.append(offset + vid)
            handle_keypoint.append(kp)
            handle_offset.append(verts[vid] - keypoints[kp])
            handle_parent.append(pair)
        parts.append((verts, tris))
        offset += len(verts)

    all_vertices, all_faces, all_face_layer = stack_meshes(parts)
    point_face = np.zeros(len(all_points), dtype=np.int64)
    point_bary = np.zeros((len(all_points), 3), dtype=np.float64)
    for li in range(len(layers)):
        sel = np.flatnonzero(point_layer == li)
        if len(sel):
            point_face[sel], point_bary[sel] = barycentric_binding(
                all_points[sel], all_vertices, all_faces, candidate_faces=np.flatnonzero(all_face_layer == li)
            )
    if clipart.shapes:  # (all_points are the shapes' points, in order)
        point_face, point_bary, moved = rebind_across_cuts(clipart.shapes, clipart.size, all_vertices, all_faces,
                                                           all_face_layer, point_face, point_bary)
        if moved:
            logger.debug("%s: %d points of outlines across a cut bound to their neighbours' side", clipart.name, moved)
    mesh = Mesh(
        vertices=all_vertices,
        faces=all_faces,
        keypoint_ids=keypoint_ids,
        handle_vertex=np.asarray(handle_vertex, dtype=np.int64),
        handle_keypoint=np.asarray(handle_keypoint, dtype=np.int64),
        handle_offset=np.asarray(handle_offset, dtype=np.float64).reshape(-1, 2),
        face_layer=all_face_layer,
        layer_names=[layer.name for layer in layers],
        point_face=point_face,
        point_bary=point_bary,
        handle_parent=np.asarray(handle_parent, dtype=np.int64).reshape(-1, 2),
    )
    logger.debug(
        "meshed %s: %d vertices, %d faces, %d layers in %.3f s",
        clipart.name, mesh.num_vertices, mesh.num_faces, mesh.num_layers, time.perf_counter() - start,
    )
    return mesh


def _triangulate(region: MultiPolygon, keypoints: np.ndarray, area_bound: float,
                 cfg: MeshConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`triangulate_polygons` of a layer's region with ``cfg``'s quality at ``area_bound``."""
    return triangulate_polygons(region, keypoints, cfg.min_angle, area_bound, cfg.max_steiner,
                                min_spacing=cfg.min_outline_spacing * float(np.sqrt(area_bound)))


def _layers_and_alphas(clipart: Clipart) -> tuple[list[Layer], list[np.ndarray]]:
    """The layers to mesh (one implicit layer without a layered rig) and their ``(H, W)`` alphas."""
    textures = np.asarray(clipart.textures)
    if textures.ndim != 4 or textures.shape[-1] != 4:
        raise MeshError(f"clipart textures must be (L, H, W, 4), got shape {textures.shape}")
    rig = clipart.rig
    if not rig.layers:
        layer = Layer("layer_0", list(range(len(clipart.shapes))), list(range(rig.num_keypoints)))
        return [layer], [clipart.alpha if len(textures) > 1 else textures[0, ..., 3]]
    if len(rig.layers) != len(textures):
        raise RigError(f"the rig has {len(rig.layers)} layers but the clipart has {len(textures)} layer textures")
    return list(rig.layers), [textures[i, ..., 3] for i in range(len(textures))]


def _shape_layers(layers: list[Layer], num_shapes: int) -> np.ndarray:
    """``(S,)`` layer index of each shape: the first layer listing it, else layer 0.

    Shapes that no layer lists go to the first layer, as the loader draws them
    into the first layer's texture.
    """
    out = np.full(num_shapes, -1, dtype=np.int64)
    for li in reversed(range(len(layers))):
        for s in layers[li].shape_ids:
            if not 0 <= s < num_shapes:
                raise RigError(f"layer {layers[li].name!r} names shape {s}, but the clipart has {num_shapes} shapes")
            out[s] = li
    out[out < 0] = 0
    return out


def _keypoint_layers(
    layers: list[Layer], silhouettes: list[MultiPolygon], keypoints: np.ndarray, limit: float
) -> list[np.ndarray]:
    """Keypoints of each layer, after checking each lies on the drawing.

    A keypoint that no layer lists joins the layer whose silhouette is nearest.
    """
    pts = shapely.points(keypoints)
    dist = np.stack([shapely.distance(sil, pts) for sil in silhouettes])  # (L, M)
    nearest = dist.min(axis=0)
    for i in np.flatnonzero(nearest > limit):
        x, y = keypoints[i]
        raise RigError(
            f"keypoint {i} at ({x:.1f}, {y:.1f}) lies outside the drawing ({nearest[i]:.1f} px away); "
            "move it onto the clipart"
        )
    members: list[set[int]] = [set() for _ in layers]
    listed: set[int] = set()
    for li, layer in enumerate(layers):
        for kp in layer.keypoint_ids:
            if not 0 <= kp < len(keypoints):
                raise RigError(f"layer {layer.name!r} names keypoint {kp}, but the rig has {len(keypoints)} keypoints")
            members[li].add(int(kp))
            listed.add(int(kp))
    for kp in range(len(keypoints)):
        if kp not in listed:
            members[int(dist[:, kp].argmin())].add(kp)
    return [np.array(sorted(m), dtype=np.int64) for m in members]


def _part_tips(clipart: Clipart) -> list[tuple[int, tuple[int, ...]]]:
    """``(tip keypoint, parent keypoints)`` of each labelled body part's last bone."""
    body = body_of(clipart.rig, mask=clipart.alpha > 0.5, size=clipart.size)
    tips = []
    for part in body.parts:
        if part.label == "torso":
            continue
        parent = (part.chain[-2],) if len(part.chain) >= 2 else tuple(part.base)
        if parent:
            tips.append((int(part.tip), tuple(int(p) for p in parent)))
    return tips


def _cut_layer(verts: np.ndarray, tris: np.ndarray, fixed_ids: np.ndarray, keypoints: np.ndarray,
               edges: np.ndarray, kp_idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One layer's mesh cut where its parts only touch; the skeleton restricted to the layer."""
    local = {int(k): i for i, k in enumerate(kp_idx)}
    layer_edges = np.array([(local[int(a)], local[int(b)]) for a, b in np.asarray(edges).reshape(-1, 2)
                            if int(a) in local and int(b) in local], dtype=np.int64).reshape(-1, 2)
    cut_v, cut_f, _ = cut_contacts(verts, tris, keypoints[kp_idx], layer_edges, keep=fixed_ids)
    return cut_v, cut_f


def _free_component_handles(verts: np.ndarray, faces: np.ndarray, component: np.ndarray, fixed_ids: np.ndarray,
                            keypoints: np.ndarray, anchors: np.ndarray) -> list[tuple[int, int]]:
    """``(vertex, keypoint)`` handle for each component holding no keypoint vertex.

    The handle is the component's vertex closest to any of the ``anchors``
    keypoints, paired with that keypoint.
    """
    vertex_component = np.full(len(verts), -1, dtype=np.int64)
    vertex_component[faces.ravel()] = np.repeat(component, 3)
    anchored = set(vertex_component[fixed_ids].tolist())
    out: list[tuple[int, int]] = []
    for comp in np.unique(component):
        if int(comp) in anchored:
            continue
        vids = np.flatnonzero(vertex_component == comp)
        d = np.linalg.norm(verts[vids, None, :] - keypoints[None, anchors, :], axis=-1)  # (n, A)
        v, a = np.unravel_index(int(d.argmin()), d.shape)
        out.append((int(vids[v]), int(anchors[a])))
    return out
