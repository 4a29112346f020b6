"""The rest mesh and its binding to the clipart's vector points."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flexiclip.mesh.handle_targets import handle_targets


@dataclass
class Mesh:
    """Triangle mesh of the (dilated) silhouette, all layers in one vertex set.

    Layers are disjoint vertex sets; a keypoint shared by two layers has one
    vertex in each. Every vertex set that would otherwise float free (a layer
    or a connected component without a keypoint) gets a *handle* that follows
    the nearest keypoint rigidly, so the Poisson system is never singular.

    Attributes
    ----------
    vertices : np.ndarray
        ``(V, 2)`` float64 rest positions in canvas pixels.
    faces : np.ndarray
        ``(F, 3)`` int64, counter-clockwise in (x right, y down) screen axes
        means positive signed area with ``cross(b - a, c - a) > 0``.
    keypoint_ids : np.ndarray
        ``(M,)`` int64, for keypoint ``i`` the vertex placed exactly on it (the
        first layer's copy when shared).
    handle_vertex : np.ndarray
        ``(C,)`` int64, vertices constrained by the solver.
    handle_keypoint : np.ndarray
        ``(C,)`` int64, keypoint each handle follows.
    handle_offset : np.ndarray
        ``(C, 2)`` float64, handle target = keypoint position + offset (zero for
        vertices that sit on their keypoint).
    face_layer : np.ndarray
        ``(F,)`` int64 layer index of each face (0 without layers); layers are
        drawn in increasing index (document order).
    layer_names : list[str]
    point_face : np.ndarray
        ``(P,)`` int64, face carrying each SVG point, the one containing it but for a few
        (all shapes' points concatenated in order; empty for raster clipart).
    point_bary : np.ndarray
        ``(P, 3)`` float64 barycentric coordinates of each SVG point in its face (summing to 1;
        in [0, 1] except for the few points bound across a cut to a nearby face,
        :mod:`flexiclip.mesh.rebind_across_cuts`).
    handle_parent : np.ndarray
        ``(C, 2)`` int64: for a handle that turns with its bone (the end of a hand
        or a head beyond its keypoint), the keypoint(s) whose mean is the bone's
        other end; ``-1`` entries are unused, and a row of ``-1`` (or an empty
        array: none) is a handle that only translates with its keypoint.
    """

    vertices: np.ndarray
    faces: np.ndarray
    keypoint_ids: np.ndarray
    handle_vertex: np.ndarray
    handle_keypoint: np.ndarray
    handle_offset: np.ndarray
    face_layer: np.ndarray
    layer_names: list[str] = field(default_factory=lambda: ["layer_0"])
    point_face: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    point_bary: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    handle_parent: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))

    @property
    def num_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def num_faces(self) -> int:
        return int(self.faces.shape[0])

    @property
    def num_layers(self) -> int:
        return len(self.layer_names)

    def handle_targets(self, keypoints: np.ndarray) -> np.ndarray:
        """Targets of the handles for keypoint positions ``(..., M, 2)`` → ``(..., C, 2)``
        (:func:`~flexiclip.mesh.handle_targets.handle_targets`)."""
        targets: np.ndarray = handle_targets(np.asarray(keypoints, dtype=np.float64), self.vertices[self.keypoint_ids],
                                             self.handle_keypoint, self.handle_offset, self.parents())
        return targets

    def parents(self) -> np.ndarray:
        """``(C, 2)`` :attr:`handle_parent`, filled with ``-1`` when the mesh has none."""
        if len(self.handle_parent) == len(self.handle_vertex):
            return np.asarray(self.handle_parent, dtype=np.int64).reshape(-1, 2)
        return np.full((len(self.handle_vertex), 2), -1, dtype=np.int64)

    def bound_points(self, vertices: np.ndarray) -> np.ndarray:
        """SVG points carried by deformed ``vertices`` ``(..., V, 2)`` → ``(..., P, 2)``."""
        corners = vertices[..., self.faces[self.point_face], :]  # (..., P, 3, 2)
        points: np.ndarray = (corners * self.point_bary[..., None]).sum(axis=-2)
        return points
