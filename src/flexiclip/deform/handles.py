"""Keypoint handles of a rest mesh: their checks, and what every deformer keeps of them.

A mesh's handles are soft constraints ``K_c V ≈ T_c``: handle ``c`` pulls vertex
``handle_vertex[c]`` to keypoint ``handle_keypoint[c]`` plus ``handle_offset[c]``.
Both deformers (:class:`~flexiclip.deform.poisson_solver.PoissonSolver` and
:class:`~flexiclip.deform.arap.ARAPDeformer`) need one on every connected part of the
mesh and weigh them with one ``constraint_weight``; :class:`HandleDeformer` holds that
common part.
"""

from __future__ import annotations

from typing import Any, TypeVar

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

import torch

from flexiclip.errors import MeshError
from flexiclip.mesh.handle_targets import handle_targets
from flexiclip.mesh.mesh import Mesh

_Deformer = TypeVar("_Deformer", bound="HandleDeformer")


def face_components(faces: np.ndarray, num_vertices: int) -> tuple[int, np.ndarray]:
    """Connected parts of a mesh: vertex sets joined by faces.

    Parameters
    ----------
    faces : np.ndarray
        ``(F, 3)`` int64 vertex indices.
    num_vertices : int
        V; vertices in no face are parts of their own.

    Returns
    -------
    count : int
        Number of parts.
    labels : np.ndarray
        ``(V,)`` part of every vertex, in ``[0, count)``.
    """
    rows = np.concatenate([faces[:, 0], faces[:, 1], faces[:, 2]])
    cols = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0]])
    graph = sp.coo_matrix((np.ones(rows.size), (rows, cols)), shape=(num_vertices, num_vertices))
    count, labels = connected_components(graph, directed=False)
    return int(count), labels


def check_handles_cover_components(mesh: Mesh) -> None:
    """Raise :class:`MeshError` unless every connected component has a handle.

    Components are vertex sets joined by faces (vertices in no face are their own
    component). Handle indices are checked against the vertex and keypoint counts.
    """
    num_v = mesh.num_vertices
    hv = np.asarray(mesh.handle_vertex, dtype=np.int64)
    hk = np.asarray(mesh.handle_keypoint, dtype=np.int64)
    num_k = int(np.asarray(mesh.keypoint_ids).shape[0])
    if hv.shape != hk.shape or np.asarray(mesh.handle_offset).shape != (hv.shape[0], 2):
        raise MeshError("mesh handle arrays disagree in length; rebuild the mesh binding")
    if hv.size and (hv.min() < 0 or hv.max() >= num_v):
        raise MeshError("a mesh handle refers to a vertex that does not exist; rebuild the mesh")
    if hk.size and (hk.min() < 0 or hk.max() >= num_k):
        raise MeshError("a mesh handle refers to a keypoint that does not exist; check the rig")
    count, labels = face_components(np.asarray(mesh.faces, dtype=np.int64), num_v)
    covered = np.zeros(count, dtype=bool)
    covered[labels[hv]] = True
    if not covered.all():
        comp = int(np.flatnonzero(~covered)[0])
        members = np.flatnonzero(labels == comp)
        raise MeshError(
            f"mesh part with {members.size} vertices (vertex {int(members[0])}) has no handle, "
            "so its position is undetermined; add a keypoint on it or bind it to one"
        )


class HandleDeformer:
    """The mesh, constraint weight and handle arrays a keypoint-driven deformer keeps.

    A subclass calls :meth:`_bind_handles` in its constructor, takes
    ``(mesh, constraint_weight=..., backend=...)`` and builds from a config with
    those two fields via :meth:`from_config`.
    """

    mesh: Mesh
    constraint_weight: float

    def _bind_handles(self, mesh: Mesh, constraint_weight: float) -> None:
        """Check ``mesh``'s handles and ``constraint_weight > 0``, keep the handle arrays."""
        if not constraint_weight > 0:
            raise ValueError(f"constraint_weight must be positive, got {constraint_weight}")
        check_handles_cover_components(mesh)
        self.mesh = mesh
        self.constraint_weight = float(constraint_weight)
        self._handle_vertex = np.asarray(mesh.handle_vertex, dtype=np.int64)
        self._handle_keypoint = np.asarray(mesh.handle_keypoint, dtype=np.int64)
        self._handle_offset = np.asarray(mesh.handle_offset, dtype=np.float64)
        self._handle_parent = mesh.parents()
        self._rest_keypoints = np.asarray(mesh.vertices, dtype=np.float64)[np.asarray(mesh.keypoint_ids)]

    def _targets_of(self, keypoints: torch.Tensor) -> torch.Tensor:
        """``(..., M, 2)`` keypoints → ``(..., C, 2)`` handle targets (handles beyond a chain's
        last keypoint turn with their bone: :func:`~flexiclip.mesh.handle_targets.handle_targets`)."""
        targets: torch.Tensor = handle_targets(keypoints, self._rest_keypoints, self._handle_keypoint,
                                               self._handle_offset, self._handle_parent)
        return targets

    @classmethod
    def from_config(cls: type[_Deformer], mesh: Mesh, config: Any) -> _Deformer:
        """Build from a config with ``constraint_weight`` and ``backend`` fields."""
        return cls(mesh, constraint_weight=config.constraint_weight, backend=config.backend)  # type: ignore[call-arg]

    @property
    def num_keypoints(self) -> int:
        """M, the number of keypoints (columns of ``targets``)."""
        return int(np.asarray(self.mesh.keypoint_ids).shape[0])

    @property
    def num_handles(self) -> int:
        """C, the number of constrained vertices."""
        return int(self._handle_vertex.shape[0])
