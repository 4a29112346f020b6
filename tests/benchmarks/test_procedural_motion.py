"""benchmarks._lib.procedural_motion: procedural target motions and jitter (fast, no rendering)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from benchmarks._lib import procedural_motion as pm
from flexiclip.guidance.keyframes import interpolate_poses, load_keyframes

# A small humanoid rig (canvas px, y down): 0 head, 1 neck, 2 hip, 3-4 left arm, 5-6 right arm,
# 7 left foot, 8 right foot. The right hand (6) is the leaf farthest from the centroid.
REST = np.array([[50, 20], [50, 35], [50, 60], [38, 40], [28, 45], [64, 38], [90, 30], [42, 85], [58, 84]],
                dtype=np.float64)
EDGES = np.array([[0, 1], [1, 2], [1, 3], [3, 4], [1, 5], [5, 6], [2, 7], [2, 8]])


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Signed angle (radians) rotating vectors a onto b, row-wise."""
    return np.arctan2(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0], (a * b).sum(-1))


@pytest.mark.parametrize("name", pm.MOTIONS)
def test_frame_zero_is_the_rest_pose_and_the_motion_loops(name):
    poses = pm.make_motion(name, REST, EDGES, 24, 128)
    assert poses.shape == (24, 9, 2)
    np.testing.assert_array_equal(poses[0], REST)
    np.testing.assert_array_equal(poses[-1], REST)
    assert np.abs(poses - REST).max() > 1.0  # it does move


def test_sway_rotates_rigidly_about_the_base_by_the_stated_angle():
    poses = pm.sway(REST, 25, angle_deg=7.0)
    base = REST[7]  # lowest keypoint (y = 85)
    np.testing.assert_allclose(pm.base_point(REST), base)
    np.testing.assert_allclose(poses[:, 7], np.repeat(base[None], 25, 0), atol=1e-12)
    rel0, rel = REST - base, poses - base
    np.testing.assert_allclose(np.linalg.norm(rel, axis=-1), np.repeat(np.linalg.norm(rel0, axis=-1)[None], 25, 0),
                               atol=1e-9)  # rigid: distances to the pivot kept
    others = [i for i in range(9) if i != 7]
    angles = angle_between(rel0[None, others], rel[:, others])  # (N, M-1), same angle for every keypoint
    np.testing.assert_allclose(angles, np.repeat(angles[:, :1], len(others), 1), atol=1e-9)
    u = np.linspace(0, 1, 25)
    np.testing.assert_allclose(angles[:, 0], math.radians(7.0) * np.sin(2 * math.pi * u), atol=1e-9)
    assert math.degrees(np.abs(angles).max()) == pytest.approx(7.0, abs=1e-9)  # reached at u = 1/4 (frame 6)
    # periodic: the second half mirrors the first (θ(1 − u) = −θ(u)), and the clip returns to rest
    np.testing.assert_allclose(angles[::-1, 0], -angles[:, 0], atol=1e-9)
    np.testing.assert_allclose(poses[-1], poses[0], atol=1e-12)


def test_jitter_has_the_stated_std_and_leaves_frame_zero():
    poses = np.repeat(REST[None], 400, axis=0)
    noisy = pm.add_jitter(poses, 2.0, seed=3)
    np.testing.assert_array_equal(noisy[0], REST)
    offsets = noisy[1:] - poses[1:]
    assert offsets.std() == pytest.approx(2.0, rel=0.05)
    assert abs(offsets.mean()) < 0.1
    corr = np.corrcoef(offsets[1:].ravel(), offsets[:-1].ravel())[0, 1]
    assert abs(corr) < 0.05  # independent from frame to frame
    np.testing.assert_array_equal(pm.add_jitter(poses, 2.0, seed=3), noisy)  # seeded
    assert not np.array_equal(pm.add_jitter(poses, 2.0, seed=4), noisy)
    np.testing.assert_array_equal(pm.add_jitter(poses, 0.0, seed=3), poses)


def test_wave_moves_only_the_outermost_chain_about_its_root():
    chain, root = pm.wave_chain(REST, EDGES)
    assert (chain, root) == ([6, 5], 1)  # right hand and elbow, about the neck
    poses = pm.wave(REST, EDGES, 24, angle_deg=20.0)
    still = [i for i in range(9) if i not in chain]
    np.testing.assert_array_equal(poses[:, still], np.repeat(REST[None, still], 24, 0))
    rel0, rel = REST[chain] - REST[root], poses[:, chain] - REST[root]
    np.testing.assert_allclose(np.linalg.norm(rel, axis=-1), np.repeat(np.linalg.norm(rel0, axis=-1)[None], 24, 0),
                               atol=1e-9)
    angles = angle_between(rel0[None], rel)
    assert math.degrees(np.abs(angles).max()) == pytest.approx(20.0, abs=0.5)  # 24 frames just miss the peak


def test_wave_on_a_path_skeleton_pivots_at_its_middle():
    rest = np.array([[10, 50], [30, 50], [50, 50], [70, 50], [95, 50]], dtype=np.float64)
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 4]])
    assert pm.wave_chain(rest, edges) == ([4, 3], 2)


def test_jump_rises_then_squashes_towards_the_ground():
    poses = pm.jump(REST, 41, height_px=16.0, squash=0.1, size=128)
    lift = REST[None, :, 1] - poses[:, :, 1]
    assert lift[:, 0].max() == pytest.approx(8.0, abs=0.05)  # 16 px at 256 px is 8 px at 128 px
    apex = int(np.argmax(lift[:, 0]))
    np.testing.assert_allclose(poses[apex] - REST, [[0, -lift[apex, 0]]] * 9, atol=1e-9)  # rigid lift
    land = 33  # u = 0.825, mid-squash (10 %): on the ground, shorter and a little wider
    assert poses[land, 7, 1] == pytest.approx(REST[7, 1], abs=1e-9)  # the lowest keypoint stays on the ground
    assert poses[land, 0, 1] == pytest.approx(REST[0, 1] + 0.1 * (85 - 20), abs=1e-9)  # the head drops 6.5 px
    width = np.ptp(poses[land, :, 0]) / np.ptp(REST[:, 0])
    assert width == pytest.approx(1.05, abs=1e-9)


def test_keyframes_file_round_trips_through_the_library(tmp_path):
    poses = pm.wave(REST, EDGES, 24)
    path = pm.write_keyframes(tmp_path / "wave.json", poses, size=128)
    assert json.loads(path.read_text())["loop"] is True
    times, keys, loop = load_keyframes(path, REST, 128)
    np.testing.assert_allclose(interpolate_poses(times, keys, 24, loop), poses, atol=1e-5)
    times, keys, loop = load_keyframes(path, REST * 2, 256)  # rescaled to another canvas
    np.testing.assert_allclose(keys, poses * 2, atol=1e-5)
