"""Automatic rig from a silhouette: medial-axis skeleton → keypoint graph.

Steps (lengths are fractions of the canvas ``size``):

1. Threshold the coverage ``alpha`` and reduce it to a working grid of about
   canvas resolution; fill small holes, drop specks; join a large piece across a
   narrow gap from the largest (a head drawn apart from its neck,
   :mod:`flexiclip.rig.near_pieces`) with a band, so the skeleton runs into it.
2. Skeletonise (:func:`skimage.morphology.skeletonize`) and turn the skeleton
   pixels into a graph: end points and junctions are nodes, the pixel chains
   between them are branches.
3. Prune short spurs (boundary noise), contract branches shorter than the
   merge distance, split loops so every edge joins two distinct keypoints.
4. Bring the count into ``[min_keypoints, max_keypoints]``: split long
   branches at their middle (elbows, knees), contract the shortest branch
   while there are too many; a skeleton too small to split (a disc) gets
   extra interior points by farthest-point sampling.

Every keypoint is a skeleton pixel, so it lies inside the silhouette; it is
then snapped to the nearest covered texture pixel if the finer texture
disagrees. Every connected component of the silhouette (at least
``min_component_fraction`` of the drawn area) gets keypoints, and edges follow
skeleton branches, so the keypoints of each component are connected.

This module holds the settings, the working mask (step 1) and the keypoint
placement; the skeleton graph (step 2) is :mod:`flexiclip.rig.skeleton_graph`, its
simplification (steps 3-4) :mod:`flexiclip.rig.skeleton_simplify`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from skimage.morphology import skeletonize
from skimage.transform import resize

from flexiclip.errors import InputError, MeshError
from flexiclip.rig.near_pieces import bridge_near_pieces
from flexiclip.rig.rig import Rig
from flexiclip.rig.skeleton_graph import SkeletonGraph, trace_skeleton
from flexiclip.rig.skeleton_simplify import contract_below, control_count, prune_spurs, split_loops
from flexiclip.rig.validate import validate_rig


@dataclass
class AutoRigConfig:
    """Settings of :func:`auto_rig` (lengths are fractions of the canvas size).

    Attributes
    ----------
    alpha_threshold : float
        Coverage above which a pixel belongs to the silhouette (0.5).
    max_grid : int
        Largest working grid side in pixels; the grid is ``min(size, max_grid)`` (512).
    hole_fraction : float
        Holes smaller than ``(hole_fraction * size)²`` are filled (0.08).
    min_component_fraction : float
        Components with less than this fraction of the drawn area get no
        keypoint of their own; the mesh ties them to the nearest one (0.005).
    spur_length : float
        Spurs (end branches at a junction) shorter than ``spur_length * size``
        or than ``spur_radius_factor`` × the local half-thickness are pruned (0.05).
    spur_radius_factor : float
        See ``spur_length`` (1.5).
    merge_distance : float
        Nodes joined by a branch shorter than ``merge_distance * size`` merge (0.04).
    split_length : float
        Branches longer than ``split_length * size`` are split at their middle
        while there is room under ``max_keypoints`` (0.2).
    min_keypoints, max_keypoints : int
        Range of the keypoint count (5, 16).
    """

    alpha_threshold: float = 0.5
    max_grid: int = 512
    hole_fraction: float = 8e-2
    min_component_fraction: float = 5e-3
    spur_length: float = 5e-2
    spur_radius_factor: float = 1.5
    merge_distance: float = 4e-2
    split_length: float = 0.2
    min_keypoints: int = 5
    max_keypoints: int = 16


def auto_rig(alpha: np.ndarray, size: int, config: AutoRigConfig | None = None) -> Rig:
    """A rig for a silhouette, from its medial-axis skeleton.

    Parameters
    ----------
    alpha : np.ndarray
        ``(H, W)`` coverage in [0, 1] at texture resolution (``H = size * supersample``).
    size : int
        Canvas side in pixels; keypoints are returned in canvas pixels.
    config : AutoRigConfig, optional
        Thresholds and keypoint range; defaults as documented there.

    Returns
    -------
    Rig
        ``keypoints`` ``(M, 2)`` canvas pixels, ordered per component (largest
        first) breadth-first from its thickest point, with
        ``min_keypoints <= M <= max_keypoints`` (fewer only when the silhouette
        covers fewer working-grid pixels; only the ``max_keypoints`` largest
        components when there are more), ``edges`` ``(E, 2)`` int64 along the
        skeleton, no layers, ``source="auto"``.

    Raises
    ------
    InputError
        If ``alpha`` is not a finite 2-D array.
    MeshError
        If the silhouette is empty.
    """
    cfg = config or AutoRigConfig()
    if size < 1 or cfg.max_keypoints < 1:
        raise InputError(f"auto rig needs a positive canvas size and max_keypoints, got {size} and {cfg.max_keypoints}")
    a = np.asarray(alpha, dtype=np.float64)
    if a.ndim != 2 or min(a.shape) < 1 or not np.isfinite(a).all():
        raise InputError(f"auto rig needs a finite (H, W) alpha image, got shape {a.shape}")
    mask = bridge_near_pieces(_working_mask(a, size, cfg))  # a head drawn apart from its neck joins the body
    if not mask.any():
        raise MeshError(
            f"the clipart's silhouette is empty (no pixel with alpha > {cfg.alpha_threshold}); nothing to rig"
        )
    g = mask.shape[0]
    lab, _ = ndimage.label(mask, structure=np.ones((3, 3)))
    areas = np.bincount(lab.ravel())[1:]
    by_area = np.argsort(-areas, kind="stable")
    keep = [int(c) + 1 for k, c in enumerate(by_area) if k == 0 or areas[c] >= cfg.min_component_fraction * areas.sum()]
    keep = keep[: max(1, cfg.max_keypoints)]
    edt = ndimage.distance_transform_edt(np.pad(mask, 1))[1:-1, 1:-1]
    skel = skeletonize(mask) & np.isin(lab, keep)
    graph = trace_skeleton(skel, lab, edt, keep)
    px = g / size  # grid pixels per canvas pixel
    prune_spurs(graph, edt, max(cfg.spur_length * g, 1.0), cfg.spur_radius_factor)
    contract_below(graph, cfg.merge_distance * g)
    split_loops(graph)
    control_count(graph, cfg.min_keypoints, cfg.max_keypoints, lab, edt, keep, cfg.split_length * g)
    return _to_rig(graph, a, lab, edt, size, px, cfg)


def _working_mask(a: np.ndarray, size: int, cfg: AutoRigConfig) -> np.ndarray:
    """``(g, g)`` bool silhouette on a square grid of side ``g = min(size, max_grid)``."""
    g = int(min(size, cfg.max_grid))
    h, w = a.shape
    if h == w and h % g == 0:
        f = h // g
        small = a.reshape(g, f, g, f).mean(axis=(1, 3))
    else:
        small = resize(a, (g, g), order=1, anti_aliasing=True, preserve_range=True)
    mask: np.ndarray = small > cfg.alpha_threshold
    holes, n = ndimage.label(~mask)
    if n:
        border = np.unique(np.concatenate([holes[0], holes[-1], holes[:, 0], holes[:, -1]]))
        hole_area = np.bincount(holes.ravel(), minlength=n + 1)
        small_hole = hole_area < (cfg.hole_fraction * g) ** 2
        small_hole[border] = False
        small_hole[0] = False
        mask |= small_hole[holes]
    return mask


def _to_rig(
    graph: SkeletonGraph, a: np.ndarray, lab: np.ndarray, edt: np.ndarray, size: int, px: float, cfg: AutoRigConfig
) -> Rig:
    """Order nodes (per component, breadth-first from the thickest point), snap to texture, build the Rig."""
    adj: dict[int, set[int]] = {n: set() for n in graph.pos}
    for u, v, _ in graph.br.values():
        if u != v:
            adj[u].add(v)
            adj[v].add(u)
    areas = np.bincount(lab.ravel())
    index: dict[int, int] = {}
    for n0 in sorted(graph.pos, key=lambda n: (-areas[graph.comp[n]], -edt[graph.pos[n]], graph.pos[n])):
        queue = [] if n0 in index else [n0]
        index.setdefault(n0, len(index))
        for n in queue:  # breadth-first: the queue grows while it is read
            for m in sorted(adj[n] - index.keys(), key=graph.pos.__getitem__):
                index[m] = len(index)
                queue.append(m)
    order = sorted(index, key=index.__getitem__)
    grid = np.array([graph.pos[n] for n in order], dtype=np.float64)  # (M, 2) rows, cols
    kp = (grid[:, ::-1] + 0.5) / px
    kp = _snap_inside(kp, a, size, cfg.alpha_threshold)
    edges = sorted({(min(index[u], index[v]), max(index[u], index[v])) for u, v, _ in graph.br.values() if u != v})
    rig = Rig(keypoints=kp, edges=np.asarray(edges, dtype=np.int64).reshape(-1, 2), layers=[], source="auto")
    validate_rig(rig, size, 0)
    return rig


def _snap_inside(kp: np.ndarray, a: np.ndarray, size: int, threshold: float) -> np.ndarray:
    """Move keypoints whose texture pixel is not covered to the nearest covered texture pixel's centre."""
    h, w = a.shape
    sx, sy = w / size, h / size
    cols = np.clip((kp[:, 0] * sx).astype(int), 0, w - 1)
    rows = np.clip((kp[:, 1] * sy).astype(int), 0, h - 1)
    bad = a[rows, cols] <= threshold
    if not bad.any():
        return kp
    _, (ir, ic) = ndimage.distance_transform_edt(a <= threshold, return_indices=True)
    out: np.ndarray = kp.copy()
    r, c = ir[rows[bad], cols[bad]], ic[rows[bad], cols[bad]]
    out[bad] = np.stack([(c + 0.5) / sx, (r + 0.5) / sy], axis=1)
    return out
