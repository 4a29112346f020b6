"""Acceptance properties of the rest mesh on every test clipart (bundled, plus shared when present)."""

from __future__ import annotations


import numpy as np
import pytest

from flexiclip.clipart.clipart import Clipart
from flexiclip.clipart.load import load
from flexiclip.mesh.build_mesh import build_mesh
from flexiclip.mesh.mesh import Mesh

from tests._support.cliparts import CLIPARTS, ClipartCase
from tests._support.meshes import triangle_angles, assert_points_in_or_near_their_faces


@pytest.fixture(scope="module", params=CLIPARTS, ids=str)
def meshed(request: pytest.FixtureRequest) -> tuple[ClipartCase, Clipart, Mesh]:
    case: ClipartCase = request.param
    clipart = load(case.svg, size=256)
    return case, clipart, build_mesh(clipart)


def test_clipart_mesh(meshed: tuple[ClipartCase, Clipart, Mesh]) -> None:
    case, clipart, m = meshed
    assert clipart.rig.source == case.rig_source
    # keypoints sit exactly on their vertices; handles reproduce the rest pose
    assert np.array_equal(m.vertices[m.keypoint_ids], clipart.rig.keypoints)
    np.testing.assert_allclose(m.handle_targets(clipart.rig.keypoints), m.vertices[m.handle_vertex], atol=1e-12)
    # every SVG point is bound, reproduced at rest, with barycentrics in range
    points = np.concatenate([s.points for s in clipart.shapes])
    assert len(points) > 0 and m.point_bary.shape == (len(points), 3)
    np.testing.assert_allclose(m.bound_points(m.vertices), points, atol=1e-9, rtol=0)
    assert_points_in_or_near_their_faces(m, 256)
    # quality
    assert triangle_angles(m.vertices, m.faces).min() >= 20.0 - 1e-6
    a, b, c = (m.vertices[m.faces[:, i]] for i in range(3))
    area = 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    assert (area > 1e-8).all()
    assert 300 <= m.num_faces <= 2500
    assert len(m.layer_names) == max(1, len(clipart.rig.layers)) and m.face_layer.max() == len(m.layer_names) - 1
