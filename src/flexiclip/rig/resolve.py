"""Choosing a clipart's rig from explicit files, files beside it, or nothing.

Rules, in order:

1. Explicit arguments win. ``rig_json`` (a file or a ready :class:`Rig`) or
   ``keypoints`` gives the keypoints; a ``keypoints`` file may be an AniClipart
   keypoint SVG (``.svg``) or a ``flexiclip-rig`` file (``.json``). Giving both
   is an error. An explicit ``skeleton`` replaces the edges and explicit
   ``layers`` replace the layers of whatever gave the keypoints.
2. Without explicit keypoints, files beside the clipart are discovered
   (:func:`~flexiclip.rig.discover.discover_rig_files`): a ``NAME_rig.json``
   first (it is complete and was written on purpose), else the AniClipart
   ``NAME_keypoint[_scaled].svg`` with ``NAME_skeleton.txt`` and
   ``NAME_layer.json``. Discovered skeleton/layer files belong to the
   discovered keypoints and are not combined with explicit keypoints.
3. Keypoints without any skeleton get the Euclidean **minimum spanning tree**
   over the keypoints as edges (``M - 1`` edges joining every keypoint with
   the least total length), so the rig is always connected.
4. Nothing found: ``None`` (the loader then builds an automatic rig).

The result is always checked with :func:`~flexiclip.rig.validate.validate_rig`.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import minimum_spanning_tree
from scipy.spatial.distance import pdist, squareform

from flexiclip.errors import InputError, RigError
from flexiclip.rig.aniclipart import read_keypoint_svg, read_layer_json, read_skeleton_txt
from flexiclip.rig.discover import discover_rig_files
from flexiclip.rig.rig import Rig
from flexiclip.rig.rig_json import load_rig_json
from flexiclip.rig.validate import validate_rig

log = logging.getLogger(__name__)


def resolve_rig(
    clipart_path: Path,
    *,
    size: int,
    num_shapes: int,
    keypoints: Path | None = None,
    skeleton: Path | None = None,
    layers: Path | None = None,
    rig_json: Path | Rig | None = None,
) -> Rig | None:
    """The rig of ``clipart_path`` following the module's rules.

    Parameters
    ----------
    clipart_path : Path
        The clipart file; rig files are discovered beside it.
    size : int
        Canvas side in pixels; keypoints are returned in its pixels.
    num_shapes : int
        Number of vector shapes of the clipart (0 for raster); bounds layer indices.
    keypoints : Path, optional
        AniClipart keypoint SVG or ``flexiclip-rig`` JSON file.
    skeleton : Path, optional
        AniClipart skeleton text file (``i j`` per line).
    layers : Path, optional
        AniClipart layer JSON file (1-based indices).
    rig_json : Path or Rig, optional
        A ``flexiclip-rig`` file or an already built rig in ``size`` pixels.

    Returns
    -------
    Rig or None
        The validated rig (``keypoints`` ``(M, 2)``, ``edges`` ``(E, 2)``), or
        ``None`` when no rig was given or found.

    Raises
    ------
    InputError
        ``"file not found: ..."`` for a missing explicit file; both
        ``keypoints`` and ``rig_json`` given; an unknown keypoint file type.
    RigError
        From the readers and the validation.
    """
    for p in (keypoints, skeleton, layers, None if isinstance(rig_json, Rig) else rig_json):
        if p is not None and not Path(p).is_file():
            raise InputError(f"file not found: {p}")
    if keypoints is not None and rig_json is not None:
        raise InputError(
            "give either a keypoints file or a rig.json, not both (a rig.json already holds the keypoints)"
        )

    rig: Rig | None
    used: list[Path] = []  # the files that gave the rig, for its origin line
    how = ""
    if rig_json is not None:
        rig = _copy(rig_json) if isinstance(rig_json, Rig) else load_rig_json(Path(rig_json), size)
        how = "a given rig" if isinstance(rig_json, Rig) else "--rig FILE"
        used += [] if isinstance(rig_json, Rig) else [Path(rig_json)]
    elif keypoints is not None:
        rig = _rig_from_keypoint_file(Path(keypoints), size)
        used.append(Path(keypoints))
        how = "AniClipart files" if rig.source == "aniclipart" else "--keypoints FILE"
    else:
        found = discover_rig_files(Path(clipart_path))
        if "rig_json" in found:
            rig = load_rig_json(found["rig_json"], size)
            used, how = [found["rig_json"]], "found beside the clipart"
            log.info("rig: using %s found beside the clipart", found["rig_json"].name)
        elif "keypoints" in found:
            rig = Rig(read_keypoint_svg(found["keypoints"], size), np.zeros((0, 2), np.int64), [], "aniclipart")
            log.info("rig: using %s found beside the clipart", found["keypoints"].name)
            used, how = [found["keypoints"]], "AniClipart files found beside the clipart"
            if skeleton is None and "skeleton" in found:
                skeleton = found["skeleton"]
            if layers is None and "layers" in found:
                layers = found["layers"]
        else:
            rig = None

    if rig is None:
        if skeleton is not None or layers is not None:
            raise RigError(
                "a skeleton or layer file was given but no keypoints were found; pass the keypoints file too"
            )
        return None

    m = rig.num_keypoints
    if m == 0:
        raise RigError("rig has zero keypoints; give a keypoint file with at least one point or use the automatic rig")
    if skeleton is not None:
        rig.edges = read_skeleton_txt(Path(skeleton), m)
    if layers is not None:
        rig.layers = read_layer_json(Path(layers), num_shapes, m)
    validate_rig(rig, size, num_shapes)
    rig.keypoints = np.asarray(rig.keypoints, dtype=np.float64)
    rig.edges = np.asarray(rig.edges, dtype=np.int64).reshape(-1, 2)
    used += [Path(p) for p in (skeleton, layers) if p is not None]
    mst = rig.edges.shape[0] == 0 and m > 1
    if mst:
        rig.edges = minimum_spanning_tree_edges(rig.keypoints)
        log.info("rig: no skeleton edges given; using the minimum spanning tree over the %d keypoints", m)
    if used:  # a ready Rig keeps its own origin (the web app's edited rig says so itself)
        bones = "; bones: minimum spanning tree" if mst else ""
        rig.origin = f"{m} keypoints from {' + '.join(p.name for p in used)} ({how}){bones}"
    elif not rig.origin:
        rig.origin = f"{m} keypoints ({how})"
    return rig


def minimum_spanning_tree_edges(points: np.ndarray) -> np.ndarray:
    """Edges of the Euclidean minimum spanning tree over ``points``.

    Parameters
    ----------
    points : np.ndarray
        ``(M, 2)`` distinct points.

    Returns
    -------
    np.ndarray
        ``(M - 1, 2)`` int64 edges ``(i, j)`` with ``i < j``, sorted; ``(0, 2)``
        for fewer than two points.
    """
    pts = np.asarray(points, dtype=np.float64)
    m = pts.shape[0]
    if m < 2:
        return np.zeros((0, 2), np.int64)
    dist = squareform(pdist(pts))
    # scipy treats a zero weight as "no edge": shift every weight by a constant,
    # which leaves the spanning tree unchanged (all trees have M - 1 edges).
    iu, ju = np.triu_indices(m, 1)
    graph = coo_matrix((dist[iu, ju] + 1.0, (iu, ju)), shape=(m, m))
    tree = minimum_spanning_tree(graph).tocoo()
    edges = np.stack([np.minimum(tree.row, tree.col), np.maximum(tree.row, tree.col)], axis=1)
    return edges[np.lexsort((edges[:, 1], edges[:, 0]))].astype(np.int64)


def _rig_from_keypoint_file(path: Path, size: int) -> Rig:
    """Keypoints from an explicit ``.svg`` (AniClipart) or ``.json`` (flexiclip-rig) file."""
    suffix = path.suffix.lower()
    if suffix == ".svg":
        return Rig(read_keypoint_svg(path, size), np.zeros((0, 2), np.int64), [], "aniclipart")
    if suffix == ".json":
        return load_rig_json(path, size)
    raise InputError(f"{path.name}: keypoints must be an AniClipart keypoint .svg or a flexiclip rig .json file")


def _copy(rig: Rig) -> Rig:
    """A copy of ``rig`` whose arrays and layer list can be replaced without touching the original."""
    return replace(
        rig,
        keypoints=np.array(rig.keypoints),
        edges=np.array(rig.edges) if np.size(rig.edges) else np.zeros((0, 2), np.int64),
        layers=[
            replace(layer, shape_ids=list(layer.shape_ids), keypoint_ids=list(layer.keypoint_ids))
            for layer in rig.layers
        ],
    )
