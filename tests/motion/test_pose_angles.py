"""Poses ⇄ root + bone angles, and the joint-angle in-betweens built on them."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flexiclip.guidance.keyframes import interpolate_poses, key_frames
from flexiclip.motion.pose_angles import angles_to_pose, bone_tree, pose_to_angles

from tests._support.cliparts import EXAMPLES


def _pip() -> tuple[np.ndarray, np.ndarray]:
    rig = json.loads((EXAMPLES / "pip_rig.json").read_text(encoding="utf-8"))
    return np.asarray(rig["keypoints"], dtype=np.float64), np.asarray(rig["edges"], dtype=np.int64)


def _rotate(p: np.ndarray, centre: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return (p - centre) @ np.array([[c, -s], [s, c]]).T + centre


def _lengths(poses: np.ndarray, edges: np.ndarray) -> np.ndarray:
    return np.linalg.norm(poses[:, edges[:, 0]] - poses[:, edges[:, 1]], axis=-1)


def test_tree_spans_every_component_and_roots_at_the_centre() -> None:
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [5, 6]])
    tree = bone_tree(edges, 8)
    assert sorted(tree.order.tolist()) == list(range(8))
    assert set(tree.roots.tolist()) == {2, 5, 7}  # path centre, a pair's first, a lone keypoint
    position = {int(v): i for i, v in enumerate(tree.order)}
    assert all(position[int(tree.parent[j])] < position[int(j)] for j in tree.children)


def test_root_ties_go_to_the_busier_keypoint_then_the_lower_index() -> None:
    # a path 0-1-2-3 with a leaf 4 on 2: keypoints 1 and 2 are both 2 bones from everything,
    # 2 has three bones and 1 two: the root is 2 (degree first), whatever the numbering
    tree = bone_tree(np.array([[0, 1], [1, 2], [2, 3], [2, 4]]), 5)
    assert tree.roots.tolist() == [2] and tree.parent[2] == -1
    swapped = bone_tree(np.array([[0, 2], [2, 1], [1, 3], [1, 4]]), 5)  # the same shape, 1 and 2 renamed
    assert swapped.roots.tolist() == [1]
    assert bone_tree(np.array([[0, 1], [1, 2], [2, 3]]), 4).roots.tolist() == [1]  # equal degrees: lower index


def test_tree_dtypes_and_the_root_marker() -> None:
    tree = bone_tree(np.array([[0, 1], [1, 2], [3, 4]]), 6)
    assert tree.order.dtype == np.int64 and tree.parent.dtype == np.int64
    assert tree.parent[tree.roots].tolist() == [-1, -1, -1]  # a root's parent is -1, as documented
    assert sorted(tree.parent.tolist()) == [-1, -1, -1, 1, 1, 3]
    empty = bone_tree(np.zeros((0, 2), dtype=np.int64), 0)
    assert empty.order.dtype == np.int64 and empty.order.shape == (0,) and empty.parent.shape == (0,)


def test_angles_are_float64_whatever_the_poses_dtype() -> None:
    rest, edges = _pip()
    tree = bone_tree(edges, len(rest))
    poses = (rest[None] + np.random.default_rng(1).normal(size=(2, *rest.shape)) * 9).astype(np.float32)
    roots, angles, lengths = pose_to_angles(poses, tree)
    assert roots.dtype == angles.dtype == lengths.dtype == np.float64
    want = pose_to_angles(poses.astype(np.float64), tree)
    assert all(np.array_equal(a, b) for a, b in zip((roots, angles, lengths), want))
    assert pose_to_angles(np.rint(poses).astype(np.int64), tree)[0].dtype == np.float64


def test_round_trip_is_exact() -> None:
    rest, edges = _pip()
    rng = np.random.default_rng(0)
    poses = rest[None] + rng.normal(size=(4, *rest.shape)) * 9
    tree = bone_tree(edges, len(rest))
    np.testing.assert_allclose(angles_to_pose(*pose_to_angles(poses, tree), tree), poses, atol=1e-10)


@pytest.mark.parametrize("loop", [False, True])
@pytest.mark.parametrize("turn", [1.2, -2.9, 3.1])
def test_in_betweens_keep_bone_lengths_and_hit_the_keys(loop: bool, turn: float) -> None:
    rest, edges = _pip()
    arm = [4, 6]  # Pip's left elbow and hand swing about the shoulder (2)
    raised = rest.copy()
    raised[arm] = _rotate(rest[arm], rest[2], turn)
    leaned = _rotate(rest, rest[11], 0.3)  # the whole figure tips over a foot
    keys = np.stack([rest, raised, leaned, rest])
    times = np.array([0.0, 1 / 3, 2 / 3, 1.0])
    out = interpolate_poses(times, keys, 19, loop=loop, edges=edges)
    np.testing.assert_allclose(_lengths(out, edges), _lengths(rest[None], edges).repeat(19, 0), atol=1e-6)
    for frame, key in zip(key_frames(times, 19, loop), keys):  # a loop's t = 1 is its frame 0
        np.testing.assert_allclose(out[frame], key, atol=1e-9)


def test_no_overshoot_beyond_the_keys() -> None:
    rest, edges = _pip()
    arm = [4, 6]
    keys = [rest]
    for a in (0.4, 1.0, 1.1, 0.2):  # the arm rises, rises more, then drops back
        k = rest.copy()
        k[arm] = _rotate(rest[arm], rest[2], a)
        keys.append(k)
    keys.append(rest)
    times = np.linspace(0.0, 1.0, len(keys))
    out = interpolate_poses(times, np.stack(keys), 25, edges=edges)
    angle = np.arctan2(out[:, 6, 1] - out[:, 2, 1], out[:, 6, 0] - out[:, 2, 0])
    rest_angle = np.arctan2(rest[6, 1] - rest[2, 1], rest[6, 0] - rest[2, 0])
    turned = np.unwrap(angle - rest_angle)
    assert turned.max() <= 1.1 + 1e-9 and turned.min() >= -1e-9
    hand_travel = np.linalg.norm(out[:, 6] - rest[6], axis=1).max()
    key_travel = max(np.linalg.norm(k[6] - rest[6]) for k in keys)
    assert hand_travel <= key_travel + 1e-9
    position = interpolate_poses(times, np.stack(keys), 25)  # the position spline passes beyond them
    assert np.linalg.norm(position[:, 6] - rest[6], axis=1).max() > key_travel
