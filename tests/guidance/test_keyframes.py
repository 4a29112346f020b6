"""Keyframes file parsing and pose interpolation."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flexiclip.errors import InputError
from flexiclip.guidance.keyframes import interpolate_poses, load_keyframes

REST = np.array([[10.0, 20.0], [30.0, 40.0], [50.0, 60.0]])


def write(tmp_path, data) -> object:
    p = tmp_path / "keys.json"
    p.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return p


def test_offsets_and_absolute_poses_are_read_and_sorted(tmp_path):
    p = write(tmp_path, {"size": 128, "keyframes": [
        {"t": 1.0, "keypoints": [[1, 2], [3, 4], [5, 6]]},
        {"t": 0.0, "offsets": {"1": [5, -5]}},
    ]})
    times, poses, loop = load_keyframes(p, REST, size=256)
    assert times.tolist() == [0.0, 1.0] and not loop
    np.testing.assert_allclose(poses[0], REST + [[0, 0], [10, -10], [0, 0]])  # offsets scaled 2x
    np.testing.assert_allclose(poses[1], [[2, 4], [6, 8], [10, 12]])


def test_interpolation_hits_keys_and_is_smooth():
    times = np.array([0.0, 0.5, 1.0])
    poses = np.stack([REST, REST + 12.0, REST])
    n = 21  # frame 10 is t = 0.5 exactly
    out = interpolate_poses(times, poses, n)
    np.testing.assert_allclose(out[0], REST, atol=1e-12)
    np.testing.assert_allclose(out[10], REST + 12.0, atol=1e-12)
    np.testing.assert_allclose(out[-1], REST, atol=1e-12)
    accel = np.abs(np.diff(out, n=2, axis=0)).max()
    assert accel < 12.0 / 10  # no frame-to-frame jumps


def test_looping_interpolation_is_periodic():
    times = np.array([0.0, 0.25, 0.5, 0.75])
    poses = np.stack([REST, REST + [5.0, 0.0], REST, REST - [5.0, 0.0]])
    out = interpolate_poses(times, poses, 24, loop=True)
    # one period t = k / 24: the keys at 0.25, 0.5, 0.75 land on frames 6, 12, 18 exactly ...
    for frame, pose in zip((0, 6, 12, 18), poses):
        np.testing.assert_allclose(out[frame], pose, atol=1e-12)
    # ... frame 24 would be frame 0, so the last frame written is not a duplicate of the first
    assert np.abs(out[-1] - out[0]).max() > 0.1
    # and the motion runs on across the seam: frame −1 → 0 → 1 is as smooth as 0 → 1 → 2
    np.testing.assert_allclose(out[1] - out[0], out[0] - out[-1], atol=0.05)


@pytest.mark.parametrize("data,needle", [
    ("{not json", "not valid JSON"),
    ({"keyframes": []}, "non-empty 'keyframes'"),
    ({"keyframes": [{"offsets": {}}]}, "needs a time"),
    ({"keyframes": [{"t": 2.0}]}, "outside [0, 1]"),
    ({"keyframes": [{"t": 0.0, "keypoints": [[1, 2]]}]}, "the rig has 3"),
    ({"keyframes": [{"t": 0.0, "offsets": {"7": [1, 1]}}]}, "keypoint 7 is invalid"),
    ({"keyframes": [{"t": 0.5}, {"t": 0.5}]}, "same time"),
])
def test_bad_keyframes_files_give_one_line_errors(tmp_path, data, needle):
    with pytest.raises(InputError) as err:
        load_keyframes(write(tmp_path, data), REST, 256)
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_missing_keyframes_file(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_keyframes(tmp_path / "nope.json", REST, 256)
