"""Shape checks of posed meshes: flipped faces, percentile stretch, far-thrown area."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from flexiclip.errors import InputError
from flexiclip.metrics.shape_integrity import (
    FAR_AREA_LIMIT,
    STRETCH_LIMIT,
    run_shape_integrity,
    shape_integrity,
)


def _grid(n: int = 10, side: float = 100.0) -> tuple[np.ndarray, np.ndarray]:
    """An ``n × n``-cell square mesh of side ``side``: ``(V, 2)`` vertices, ``(F, 3)`` faces."""
    xs = np.linspace(0.0, side, n + 1)
    vertices = np.array([(x, y) for y in xs for x in xs])
    faces = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            faces += [(a, a + 1, a + n + 2), (a, a + n + 2, a + n + 1)]
    return vertices, np.array(faces)


def _rotate(points: np.ndarray, degrees: float, about: np.ndarray) -> np.ndarray:
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return (points - about) @ np.array([[c, -s], [s, c]]).T + about


def test_identity_passes() -> None:
    rest, faces = _grid()
    result = shape_integrity(np.stack([rest, rest]), faces, rest)
    assert result.passed
    assert result.worst["bad_faces"] == 0
    np.testing.assert_allclose(result.stretch, 1.0)
    np.testing.assert_allclose(result.far_area, 0.0)
    assert result.size == pytest.approx(100.0 * np.sqrt(2.0))


def test_rigid_motion_passes() -> None:
    rest, faces = _grid()
    moved = _rotate(rest, 70.0, np.array([30.0, -20.0])) + np.array([15.0, 40.0])
    result = shape_integrity(np.stack([rest, moved]), faces, rest)
    assert result.passed
    assert result.flipped.tolist() == [0, 0] and result.degenerate.tolist() == [0, 0]
    np.testing.assert_allclose(result.stretch, 1.0, atol=1e-9)
    np.testing.assert_allclose(result.compression, 1.0, atol=1e-9)
    np.testing.assert_allclose(result.far_area, 0.0, atol=1e-12)


def test_mirrored_mesh_is_flipped() -> None:
    rest, faces = _grid()
    mirrored = rest * np.array([-1.0, 1.0])
    result = shape_integrity(np.stack([rest, mirrored]), faces, rest)
    assert result.flipped.tolist() == [0, len(faces)]
    assert result.violations["flipped"] == [1]
    assert not result.passed
    # A mirror is no rotation: the best rigid fit leaves most of the area far away.
    assert result.far_area[1] > FAR_AREA_LIMIT


def test_a_collapsed_face_is_degenerate() -> None:
    rest, faces = _grid(2, 10.0)
    frame = rest.copy()
    frame[4] = (5.0, 1e-3)  # the centre onto the bottom edge: faces (0, 1, 4) and (1, 5, 4) folded flat
    result = shape_integrity(frame[None], faces, rest)
    assert result.flipped[0] == 0 and result.degenerate[0] == 2
    assert result.violations["flipped"] == [0]


def test_one_stretched_face_is_found() -> None:
    rest, faces = _grid()
    frame = rest.copy()
    frame[60] += np.array([25.0, 0.0])  # one interior vertex pulled 2.5 cells sideways
    result = shape_integrity(np.stack([rest, frame]), faces, rest)
    assert result.stretch[0] == pytest.approx(1.0)
    assert result.stretch[1] > STRETCH_LIMIT
    assert result.violations["stretch"] == [1]
    assert result.far_area[1] < FAR_AREA_LIMIT


def test_half_thrown_far_is_flagged() -> None:
    rest, faces = _grid()
    frame = rest.copy()
    right = rest[:, 0] > 50.0
    frame[right] += np.array([0.0, 80.0])  # the right half thrown down by 80 % of the side
    result = shape_integrity(np.stack([rest, frame, rest]), faces, rest)
    assert result.far_area[1] > FAR_AREA_LIMIT
    assert result.violations["far_area"] == [1]
    assert result.far_area[0] == result.far_area[2] == 0.0


def test_winding_of_the_rest_mesh_does_not_matter() -> None:
    rest, faces = _grid()
    faces = faces.copy()
    faces[::2] = faces[::2, ::-1]  # half of the faces wound the other way
    moved = _rotate(rest, -30.0, rest.mean(axis=0))
    assert shape_integrity(moved[None], faces, rest).passed


def test_bad_input_is_a_value_error() -> None:
    rest, faces = _grid(2)
    with pytest.raises(ValueError, match="faces index"):
        shape_integrity(rest[None], faces + 100, rest)
    with pytest.raises(ValueError, match="points per frame"):
        shape_integrity(rest[None, :3], faces, rest)


def test_run_folder(tmp_path: Path) -> None:
    rest, faces = _grid()
    (tmp_path / "trajectories.json").write_text(json.dumps({"fps": 10, "size": [128, 128], "keypoints": [[[0, 0]]]}))
    np.savez(tmp_path / "meshes.npz", vertices=np.stack([rest, rest + 1.0]), faces=faces, rest=rest)
    result = run_shape_integrity(tmp_path)
    assert result.passed
    summary = result.to_dict()
    assert summary["passed"] and summary["violations"] == {"flipped": [], "stretch": [], "far_area": []}
    assert len(summary["per_frame"]["stretch"]) == 2
    with pytest.raises(InputError):
        run_shape_integrity(tmp_path / "missing")
