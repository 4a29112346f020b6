"""Does every frame keep its shape? Flipped faces, face stretch and far-thrown area.

The three checks of issue 20 ("no silent wrecks") on the posed meshes of a run
(``meshes.npz``: ``vertices`` ``(N, V, 2)``, ``faces`` ``(F, 3)``, ``rest``
``(V, 2)``). Per frame ``t`` and face ``f``, ``J_t(f)`` is the 2×2 deformation
gradient that maps the rest triangle onto the frame's triangle.

* **Flipped** faces: ``det J ≤ 0`` (the triangle's orientation reversed, or it
  collapsed to a line); **degenerate** faces: ``0 < det J < DEGENERATE_DET``
  (folded almost flat). Both count against the frame (``bad = flipped +
  degenerate``). The rest winding does not matter: ``det J`` is the ratio of
  signed areas, frame over rest.
* **Stretch**: ``σ_max(J)``, the largest singular value, and its
  ``STRETCH_PERCENTILE``-th percentile over the faces (unweighted, one value
  per face, as in the issue). **Compression** is reported beside it, not
  judged: the same percentile of ``1 / σ_min(J)``.
* **Far area**: the best rigid motion ``x ↦ R x + c`` of the whole figure (rest
  → frame, ``det R = +1``, area-weighted Kabsch fit of the vertices), then the
  fraction of the figure's area whose faces' centroids end more than
  ``FAR_DISTANCE × size`` from where that rigid motion puts them. **size** is
  the diagonal of the rest mesh's bounding box (scale-free, and the same for a
  tall figure and a wide one of the same extent).

Faces whose rest area is below ``1e-12`` of the mean face area have no
deformation gradient and are left out of every count.

A frame violates the issue's acceptance when ``bad > FLIP_LIMIT``, ``stretch >
STRETCH_LIMIT`` or ``far_area > FAR_AREA_LIMIT``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexiclip.metrics._arrays import ArrayLike, as_points, to_numpy
from flexiclip.runs.layout import require_run_dir
from flexiclip.runs.read import read_meshes

__all__ = [
    "DEGENERATE_DET",
    "FAR_AREA_LIMIT",
    "FAR_DISTANCE",
    "FLIP_LIMIT",
    "STRETCH_LIMIT",
    "STRETCH_PERCENTILE",
    "ShapeIntegrity",
    "run_shape_integrity",
    "shape_integrity",
]

#: Flipped or degenerate faces a frame may have (the issue: none).
FLIP_LIMIT = 0
#: ``det J`` below this (area ratio frame / rest) counts as folded flat.
DEGENERATE_DET = 1e-3
#: Percentile of the per-face stretch ``σ_max`` that is judged.
STRETCH_PERCENTILE = 99.9
#: Largest allowed percentile stretch (the issue: 2×).
STRETCH_LIMIT = 2.0
#: A face is *far* beyond this fraction of the rest bounding-box diagonal.
FAR_DISTANCE = 0.15
#: Largest allowed fraction of the figure's area that is far (the issue: 35 %).
FAR_AREA_LIMIT = 0.35

_REST_AREA_EPS = 1e-12
_MIN_SINGULAR = 1e-9


@dataclass(frozen=True)
class ShapeIntegrity:
    """Per-frame shape checks of one clip; the arrays have one value per frame.

    :attr:`violations` lists the frames over the issue's limits, :attr:`passed`
    says whether there are none.

    Attributes
    ----------
    flipped : np.ndarray
        ``(N,)`` int, faces with ``det J ≤ 0``.
    degenerate : np.ndarray
        ``(N,)`` int, faces with ``0 < det J < DEGENERATE_DET``.
    stretch : np.ndarray
        ``(N,)`` float, ``STRETCH_PERCENTILE``-th percentile of ``σ_max(J)``.
    compression : np.ndarray
        ``(N,)`` float, the same percentile of ``1 / σ_min(J)`` (inf where a
        face collapsed: ``1e9``); reported, not judged.
    far_area : np.ndarray
        ``(N,)`` float in ``[0, 1]``, area fraction farther than
        ``far_distance`` from the frame's best rigid motion.
    size : float
        The figure's size: the rest bounding-box diagonal, pixels.
    far_distance : float
        ``FAR_DISTANCE × size``, pixels.
    """

    flipped: np.ndarray
    degenerate: np.ndarray
    stretch: np.ndarray
    compression: np.ndarray
    far_area: np.ndarray
    size: float
    far_distance: float

    @property
    def bad_faces(self) -> np.ndarray:
        """``(N,)`` int, flipped plus degenerate faces per frame."""
        return self.flipped + self.degenerate

    @property
    def worst(self) -> dict[str, float]:
        """Worst frame value of each measure: ``bad_faces``, ``stretch``, ``compression``, ``far_area``."""
        return {"bad_faces": int(self.bad_faces.max()), "stretch": float(self.stretch.max()),
                "compression": float(self.compression.max()), "far_area": float(self.far_area.max())}

    @property
    def violations(self) -> dict[str, list[int]]:
        """Frames (0-based) that break each limit: ``flipped``, ``stretch``, ``far_area``."""
        return {
            "flipped": np.flatnonzero(self.bad_faces > FLIP_LIMIT).tolist(),
            "stretch": np.flatnonzero(self.stretch > STRETCH_LIMIT).tolist(),
            "far_area": np.flatnonzero(self.far_area > FAR_AREA_LIMIT).tolist(),
        }

    @property
    def passed(self) -> bool:
        """Whether no frame breaks any limit."""
        return not any(self.violations.values())

    def describe(self) -> str:
        """What breaks where, in one line: ``"faces fold or flip at frames 3-5; faces stretch
        past 2x at frame 4"`` (empty when :attr:`passed`)."""
        what = {"flipped": "faces fold or flip", "stretch": f"faces stretch past {STRETCH_LIMIT:g}x",
                "far_area": f"over {FAR_AREA_LIMIT:.0%} of the figure is thrown far from its rigid motion"}
        parts = []
        for key, frames in self.violations.items():
            if frames:
                parts.append(f"{what[key]} at frame{'s' if len(frames) > 1 else ''} {_spans(frames)}")
        return "; ".join(parts)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: worst values, violating frames and the per-frame arrays.

        Returns
        -------
        dict
        """
        return {
            "passed": self.passed,
            "worst": {k: round(v, 4) for k, v in self.worst.items()},
            "violations": self.violations,
            "size_px": round(self.size, 3),
            "far_distance_px": round(self.far_distance, 3),
            "per_frame": {
                "flipped": self.flipped.tolist(),
                "degenerate": self.degenerate.tolist(),
                "stretch": np.round(self.stretch, 4).tolist(),
                "far_area": np.round(self.far_area, 4).tolist(),
            },
        }


def _spans(frames: list[int]) -> str:
    """``[1, 2, 3, 7]`` → ``"1-3, 7"``."""
    out: list[str] = []
    start = prev = frames[0]
    for f in [*frames[1:], None]:
        if f is not None and f == prev + 1:
            prev = f
            continue
        out.append(str(start) if start == prev else f"{start}-{prev}")
        if f is not None:
            start = prev = f
    return ", ".join(out)


def shape_integrity(vertices: ArrayLike, faces: ArrayLike, rest: ArrayLike) -> ShapeIntegrity:
    """The shape checks of every frame against the rest mesh.

    Parameters
    ----------
    vertices : array-like
        ``(N, V, 2)`` posed vertices per frame, pixels.
    faces : array-like
        ``(F, 3)`` integer vertex indices.
    rest : array-like
        ``(V, 2)`` rest vertices, pixels.

    Returns
    -------
    ShapeIntegrity

    Raises
    ------
    ValueError
        On wrong shapes, non-finite values, out-of-range face indices or a
        rest mesh without area.
    """
    verts = as_points(vertices, "vertices", 3, "(N, V, 2)")
    rest_v = as_points(rest, "rest", 2, "(V, 2)")
    tri = to_numpy(faces)
    if tri.ndim != 2 or tri.shape[1] != 3 or tri.shape[0] == 0 or not np.issubdtype(tri.dtype, np.integer):
        raise ValueError(f"faces must be a non-empty (F, 3) integer array, got {tri.shape} {tri.dtype}")
    if verts.shape[1] != rest_v.shape[0]:
        raise ValueError(f"vertices have {verts.shape[1]} points per frame but rest has {rest_v.shape[0]}")
    if tri.min() < 0 or tri.max() >= rest_v.shape[0]:
        raise ValueError(f"faces index vertices outside 0..{rest_v.shape[0] - 1}")

    rest_edges = _edge_matrix(rest_v, tri)  # (F, 2, 2)
    rest_signed = 0.5 * np.linalg.det(rest_edges)
    keep = np.abs(rest_signed) > _REST_AREA_EPS * max(float(np.abs(rest_signed).mean()), _REST_AREA_EPS)
    if not keep.any():
        raise ValueError("the rest mesh has no face with area")
    tri, rest_edges, area = tri[keep], rest_edges[keep], np.abs(rest_signed[keep])
    inverse = np.linalg.inv(rest_edges)
    centroid_weights = _centroid_vertex_weights(tri, area, rest_v.shape[0])
    size = float(np.linalg.norm(rest_v.max(axis=0) - rest_v.min(axis=0)))
    far_distance = FAR_DISTANCE * size

    n = verts.shape[0]
    flipped = np.zeros(n, dtype=np.int64)
    degenerate = np.zeros(n, dtype=np.int64)
    stretch = np.zeros(n)
    compression = np.zeros(n)
    far_area = np.zeros(n)
    for t in range(n):
        jac = _edge_matrix(verts[t], tri) @ inverse  # (F, 2, 2)
        det = np.linalg.det(jac)
        flipped[t] = int(np.count_nonzero(det <= 0.0))
        degenerate[t] = int(np.count_nonzero((det > 0.0) & (det < DEGENERATE_DET)))
        s_max, s_min = _singular_values(jac)
        stretch[t] = float(np.percentile(s_max, STRETCH_PERCENTILE))
        compression[t] = float(np.percentile(1.0 / np.maximum(s_min, _MIN_SINGULAR), STRETCH_PERCENTILE))
        far_area[t] = _far_area(rest_v, verts[t], tri, area, centroid_weights, far_distance)
    return ShapeIntegrity(flipped, degenerate, stretch, compression, far_area, size, far_distance)


def run_shape_integrity(run_dir: str | os.PathLike[str]) -> ShapeIntegrity:
    """:func:`shape_integrity` of a run folder's ``meshes.npz``.

    Parameters
    ----------
    run_dir : str or PathLike
        The ``--out`` folder of ``flexiclip animate``.

    Returns
    -------
    ShapeIntegrity

    Raises
    ------
    flexiclip.errors.InputError
        If the folder is not a run folder.
    ValueError
        If ``meshes.npz`` is missing, unreadable or malformed.
    """
    vertices, faces, rest = read_meshes(require_run_dir(Path(run_dir)))
    return shape_integrity(vertices, faces, rest)


def _edge_matrix(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(F, 2, 2)`` matrices with columns ``b − a`` and ``c − a`` of every face ``(a, b, c)``."""
    a, b, c = points[faces[:, 0]], points[faces[:, 1]], points[faces[:, 2]]
    return np.stack([b - a, c - a], axis=-1)


def _singular_values(jac: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form singular values ``(σ_max, σ_min)`` of ``(F, 2, 2)`` matrices, each ``(F,)``."""
    p = 0.5 * (jac[:, 0, 0] + jac[:, 1, 1])
    q = 0.5 * (jac[:, 0, 0] - jac[:, 1, 1])
    r = 0.5 * (jac[:, 1, 0] + jac[:, 0, 1])
    s = 0.5 * (jac[:, 1, 0] - jac[:, 0, 1])
    hyp_plus, hyp_minus = np.hypot(p, s), np.hypot(q, r)
    return hyp_plus + hyp_minus, np.abs(hyp_plus - hyp_minus)


def _centroid_vertex_weights(faces: np.ndarray, area: np.ndarray, num_vertices: int) -> np.ndarray:
    """``(V,)`` vertex weights ``Σ area / 3`` of the incident faces (the area-weighted fit's weights)."""
    weights = np.zeros(num_vertices)
    np.add.at(weights, faces.ravel(), np.repeat(area / 3.0, 3))
    return weights


def _far_area(rest: np.ndarray, frame: np.ndarray, faces: np.ndarray, area: np.ndarray,
              weights: np.ndarray, far_distance: float) -> float:
    """Area fraction of the faces whose centroid is farther than ``far_distance`` from the best rigid motion.

    Parameters
    ----------
    rest, frame : np.ndarray
        ``(V, 2)`` rest and posed vertices.
    faces : np.ndarray
        ``(F, 3)`` faces with area.
    area : np.ndarray
        ``(F,)`` rest face areas.
    weights : np.ndarray
        ``(V,)`` vertex weights of the Kabsch fit.
    far_distance : float
        Pixels.

    Returns
    -------
    float
    """
    rotation, offset = _kabsch(rest, frame, weights)
    residual = frame - (rest @ rotation.T + offset)  # (V, 2)
    centroid_residual = residual[faces].mean(axis=1)  # (F, 2)
    far = np.linalg.norm(centroid_residual, axis=1) > far_distance
    return float(area[far].sum() / area.sum())


def _kabsch(source: np.ndarray, target: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weighted least-squares rotation ``R`` (``det R = +1``) and offset ``c`` with ``R·source + c ≈ target``.

    Parameters
    ----------
    source, target : np.ndarray
        ``(V, 2)`` points.
    weights : np.ndarray
        ``(V,)`` non-negative weights with a positive sum.

    Returns
    -------
    tuple[np.ndarray, np.ndarray]
        ``(2, 2)`` rotation and ``(2,)`` offset.
    """
    w = weights / weights.sum()
    mu_s, mu_t = w @ source, w @ target
    cov = (target - mu_t).T @ ((source - mu_s) * w[:, None])  # Σ w (t − μt)(s − μs)ᵀ
    u, _, vt = np.linalg.svd(cov)
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    rotation = u @ np.diag([1.0, d]) @ vt
    return rotation, mu_t - rotation @ mu_s
