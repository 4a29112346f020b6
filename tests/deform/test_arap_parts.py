"""arap: the edge neighbourhoods, the parts held by one handle, the input checks and their messages, the second
factor's backend, and rotations that stay rotations where the targets shrink."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from flexiclip.deform.arap import ARAPDeformer, _edge_neighbourhoods
from flexiclip.errors import MeshError

from tests.deform.test_arap import _disk


def test_edge_neighbourhoods_list_each_edge_once_with_its_opposite_corners() -> None:
    """Two squares of two triangles, sharing a side: interior edges have two opposite corners, boundary edges
    one (padded with ``i``, not valid)."""
    faces = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])
    nbhd, valid = _edge_neighbourhoods(faces)
    assert nbhd.dtype == np.int64 and valid.dtype == bool and nbhd.shape == valid.shape == (9, 4)
    expected: dict[tuple[int, int], set[int]] = {}
    for f in faces.tolist():
        for k in range(3):
            i, j, o = f[k], f[(k + 1) % 3], f[(k + 2) % 3]
            expected.setdefault((min(i, j), max(i, j)), set()).add(o)
    seen = set()
    for (i, j, left, right), ok in zip(nbhd.tolist(), valid.tolist(), strict=True):
        assert i < j and (i, j) not in seen
        seen.add((i, j))
        assert ok[:3] == [True, True, True]
        if len(expected[(i, j)]) == 2:
            assert {left, right} == expected[(i, j)] and ok[3]
        else:
            assert {left} == expected[(i, j)] and right == i and not ok[3]
    assert seen == set(expected)


def test_an_edge_in_three_faces_is_refused() -> None:
    with pytest.raises(MeshError) as err:
        _edge_neighbourhoods(np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]]))
    assert str(err.value) == "mesh has an edge shared by more than two faces; re-mesh the silhouette"


def test_parts_with_one_distinct_handle_vertex() -> None:
    """Three triangles: one held by two handles on one vertex (one distinct), one by two vertices, one by one."""
    mesh = dataclasses.replace(
        _disk(n_boundary=12, max_area=400.0, num_keys=3),
        vertices=np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [5.0, 0.0], [6.0, 0.0], [5.0, 1.0],
                           [9.0, 0.0], [10.0, 0.0], [9.0, 1.0]]),
        faces=np.array([[0, 1, 2], [3, 4, 5], [6, 7, 8]]), keypoint_ids=np.array([0, 3, 6]),
        handle_vertex=np.array([0, 0, 3, 4, 6]), handle_keypoint=np.array([0, 0, 1, 1, 2]),
        handle_offset=np.zeros((5, 2)), handle_parent=np.zeros((0, 2), np.int64))
    deformer = ARAPDeformer(mesh, backend="scipy")
    vertex, handle = deformer._single_handle_parts(np.asarray(mesh.faces), 9)
    assert vertex.tolist() == [0, 1, 2, 6, 7, 8]
    assert [int(mesh.handle_vertex[h]) for h in handle] == [0, 0, 0, 6, 6, 6]


def test_inputs_are_checked_and_the_backend_holds_for_both_factors() -> None:
    mesh = _disk(n_boundary=12, max_area=400.0, num_keys=3)
    deformer = ARAPDeformer(mesh, backend="scipy")
    assert deformer._factor1.backend == deformer._factor2.backend == "scipy"
    m, c = deformer.num_keypoints, deformer.num_handles
    for bad in (torch.zeros(m, 2, dtype=torch.float64), torch.zeros(1, m + 1, 2, dtype=torch.float64)):
        with pytest.raises(ValueError) as err:
            deformer(bad)
        assert str(err.value) == f"targets must be (N, {m}, 2), got {tuple(bad.shape)}"
    for bad in (torch.zeros(c, 2, dtype=torch.float64), torch.zeros(1, c + 1, 2, dtype=torch.float64)):
        with pytest.raises(ValueError) as err:
            deformer.forward_handles(bad)
        assert str(err.value) == f"handle targets must be (N, {c}, 2), got {tuple(bad.shape)}"


def test_shrunk_targets_keep_most_of_the_edge_lengths() -> None:
    """Keypoints pulled to half their spread: the local similarities shrink, but step 2 fits the rest edges
    rotated by their rotations only, so edges keep about 80 % of their length (a similarity would give 50 %)."""
    mesh = _disk()
    deformer = ARAPDeformer(mesh, backend="scipy")
    rest = torch.as_tensor(mesh.vertices, dtype=torch.float64)
    keys = rest[torch.as_tensor(mesh.keypoint_ids)]
    centre = keys.mean(dim=0)
    out = deformer(((keys - centre) * 0.5 + centre)[None])[0].numpy()
    e = deformer._nbhd[:, :2]
    ratio = np.linalg.norm(out[e[:, 0]] - out[e[:, 1]], axis=1) / np.linalg.norm(rest.numpy()[e[:, 0]]
                                                                                   - rest.numpy()[e[:, 1]], axis=1)
    assert 0.7 < float(ratio.mean()) < 0.95
