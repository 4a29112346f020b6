"""handles: from_config, the connected parts, the handle checks and their messages, the weight check."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexiclip.deform.arap import ARAPConfig, ARAPDeformer
from flexiclip.deform.handles import check_handles_cover_components, face_components
from flexiclip.deform.poisson_solver import PoissonSolver, PoissonSolverConfig
from flexiclip.errors import MeshError
from flexiclip.mesh.mesh import Mesh

from tests.deform.test_poisson_solver import _small_mesh


def test_from_config_passes_the_mesh_the_weight_and_the_backend() -> None:
    mesh = _small_mesh()
    for cls, config in ((PoissonSolver, PoissonSolverConfig(constraint_weight=7.5, backend="scipy")),
                        (ARAPDeformer, ARAPConfig(constraint_weight=3.25, backend="scipy"))):
        deformer = cls.from_config(mesh, config)
        assert isinstance(deformer, cls) and deformer.mesh is mesh
        assert deformer.constraint_weight == config.constraint_weight
        factor = deformer.factor if isinstance(deformer, PoissonSolver) else deformer._factor1
        assert factor.backend == "scipy", cls  # not "auto"'s pick (cholespy where installed)


def _two_triangles(handles: list[int], keypoints: list[int] | None = None) -> Mesh:
    """Two separate triangles (vertices 0–2 and 3–5), a keypoint on vertex 0, handles on ``handles``."""
    vertices = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [5.0, 0.0], [6.0, 0.0], [5.0, 1.0]])
    hv = np.asarray(handles, dtype=np.int64)
    hk = np.asarray(keypoints if keypoints is not None else [0] * len(handles), dtype=np.int64)
    return dataclasses.replace(_small_mesh(), vertices=vertices, faces=np.array([[0, 1, 2], [3, 4, 5]]),
                               keypoint_ids=np.array([0]), handle_vertex=hv, handle_keypoint=hk,
                               handle_offset=np.zeros((len(handles), 2)), handle_parent=np.zeros((0, 2), np.int64))


def test_face_components_counts_vertices_in_no_face_as_parts_of_their_own() -> None:
    faces = np.array([[0, 1, 2], [2, 3, 4], [5, 6, 7]])
    count, labels = face_components(faces, 10)  # vertices 8 and 9 are in no face
    assert count == 4 and labels.shape == (10,)
    assert len({labels[k] for k in (0, 1, 2, 3, 4)}) == 1 and len({labels[k] for k in (5, 6, 7)}) == 1
    assert len({labels[0], labels[5], labels[8], labels[9]}) == 4


def test_handle_checks_name_what_is_wrong() -> None:
    check_handles_cover_components(_two_triangles([0, 3]))  # both parts held
    cases = [
        (dataclasses.replace(_two_triangles([0, 3]), handle_offset=np.zeros((3, 2))),
         "mesh handle arrays disagree in length; rebuild the mesh binding"),
        (dataclasses.replace(_two_triangles([0, 3]), handle_keypoint=np.array([0])),
         "mesh handle arrays disagree in length; rebuild the mesh binding"),
        (_two_triangles([0, -1]), "a mesh handle refers to a vertex that does not exist; rebuild the mesh"),
        (_two_triangles([0, 6]), "a mesh handle refers to a vertex that does not exist; rebuild the mesh"),
        (_two_triangles([0, 3], [0, -1]), "a mesh handle refers to a keypoint that does not exist; check the rig"),
        (_two_triangles([0, 3], [0, 1]), "a mesh handle refers to a keypoint that does not exist; check the rig"),
        # the part without a handle is named by its size and its first vertex
        (_two_triangles([0, 1]), "mesh part with 3 vertices (vertex 3) has no handle, so its position is "
                                 "undetermined; add a keypoint on it or bind it to one"),
        (_two_triangles([4]), "mesh part with 3 vertices (vertex 0) has no handle, so its position is "
                              "undetermined; add a keypoint on it or bind it to one"),
        (_two_triangles([]), "mesh part with 3 vertices (vertex 0) has no handle, so its position is "
                             "undetermined; add a keypoint on it or bind it to one"),
    ]
    for mesh, message in cases:
        with pytest.raises(MeshError) as err:
            check_handles_cover_components(mesh)
        assert str(err.value) == message, (mesh.handle_vertex, mesh.handle_keypoint)


@pytest.mark.parametrize("weight", [0.0, -1.0, float("nan")])
def test_a_deformer_refuses_a_weight_that_is_not_positive(weight: float) -> None:
    with pytest.raises(ValueError) as err:
        PoissonSolver(_small_mesh(), constraint_weight=weight)
    assert str(err.value) == f"constraint_weight must be positive, got {weight}"
