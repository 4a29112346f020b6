"""OpenPose, COCO and MediaPipe readers: a clip's frontal projection read back; malformed files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flexiclip.errors import InputError
from flexiclip.mocap.load import load_clip

from tests._support.mocap import (arm_swing_poses, frontal_points, write_bvh, write_coco, write_mediapipe,
                                  write_openpose)

JOINTS = ("left_shoulder", "left_elbow", "left_wrist", "right_hip", "right_knee", "right_ankle", "head")


@pytest.fixture(scope="module")
def clip3d(tmp_path_factory):
    return load_clip(write_bvh(tmp_path_factory.mktemp("bvh") / "swing.bvh", arm_swing_poses(12)))


def check_same(clip, pts, layout, names=JOINTS):
    from flexiclip.mocap.joint_names import LAYOUTS

    for name in names:
        k = LAYOUTS[layout].index(name)
        np.testing.assert_allclose(clip.joints[name], pts[:, k], atol=1e-4, err_msg=name)
    mid = (clip.joints["left_hip"] + clip.joints["right_hip"]) / 2
    np.testing.assert_allclose(clip.joints["pelvis"], mid)


@pytest.mark.parametrize("layout", ["body_25", "coco_18"])
def test_openpose_folder(clip3d, tmp_path, layout):
    pts = frontal_points(clip3d, layout)
    clip = load_clip(write_openpose(tmp_path / "op", pts))
    assert (clip.source, clip.family, clip.frames, clip.dims) == ("openpose", layout, 12, 2)
    check_same(clip, pts, layout)


def test_openpose_missing_points_are_filled_from_the_nearest_frames(clip3d, tmp_path):
    pts = frontal_points(clip3d, "body_25")
    k = 6  # left elbow
    holed = pts.copy()
    holed[4:6, k] = np.nan
    clip = load_clip(write_openpose(tmp_path / "op", holed))
    expected = pts[3, k] + (pts[6, k] - pts[3, k]) * np.array([[1 / 3], [2 / 3]])
    np.testing.assert_allclose(clip.joints["left_elbow"][4:6], expected, atol=1e-4)


def test_openpose_picks_the_most_confident_person(clip3d, tmp_path):
    pts = frontal_points(clip3d, "coco_18")
    folder = write_openpose(tmp_path / "op", pts)
    first = sorted(folder.glob("*.json"))[0]
    doc = json.loads(first.read_text())
    doc["people"].insert(0, {"pose_keypoints_2d": [1.0, 1.0, 0.05] * 18})
    first.write_text(json.dumps(doc))
    check_same(load_clip(folder), pts, "coco_18")


def test_coco_results(clip3d, tmp_path):
    pts = frontal_points(clip3d, "coco_17")
    path = write_coco(tmp_path / "coco.json", pts)
    dets = json.loads(path.read_text())
    dets.append({"image_id": 3, "keypoints": [5.0, 5.0, 2] * 17, "score": 0.1})  # a weaker second detection
    path.write_text(json.dumps(dets[::-1]))  # order does not matter: image_id is the frame
    clip = load_clip(path)
    assert (clip.source, clip.frames) == ("coco", 12)
    check_same(clip, pts, "coco_17")


def test_mediapipe_landmarks_scale_by_the_image_size(clip3d, tmp_path):
    pts = frontal_points(clip3d, "mediapipe_33")
    clip = load_clip(write_mediapipe(tmp_path / "mp.json", pts, 640.0, 800.0))
    assert (clip.source, clip.family, clip.fps) == ("mediapipe", "mediapipe_33", 30.0)
    check_same(clip, pts, "mediapipe_33")


def test_mediapipe_bare_list_and_low_visibility(clip3d, tmp_path):
    pts = frontal_points(clip3d, "mediapipe_33")
    frames = [[[x, y, 0.0, 0.9] if np.isfinite(x) else [0.0, 0.0, 0.0, 0.0] for x, y in frame]
              for frame in pts.tolist()]
    frames[2][13] = [0.0, 0.0, 0.0, 0.1]  # left elbow unseen in frame 2
    path = tmp_path / "bare.json"
    path.write_text(json.dumps(frames))
    clip = load_clip(path)
    np.testing.assert_allclose(clip.joints["left_elbow"][2], (pts[1, 13] + pts[3, 13]) / 2, atol=1e-6)


@pytest.mark.parametrize("content, message", [
    ({"people": [{"pose_keypoints_2d": [1.0] * 70}]}, "75 \\(BODY_25\\) or 54"),
    ({"people": [{"pose_keypoints_2d": [float("nan")] * 75}]}, "finite"),
    ({"nobody": []}, "no 'people'"),
    ({"people": []}, "nobody is seen"),
])
def test_openpose_malformed(tmp_path, content, message):
    (tmp_path / "a_keypoints.json").write_text(json.dumps(content))
    with pytest.raises(InputError, match=message):
        load_clip(tmp_path)


@pytest.mark.parametrize("content, message", [
    ([{"image_id": 0, "keypoints": [1.0] * 50}], "51 values"),
    ([{"image_id": "a", "keypoints": [1.0] * 51}], "image_id"),
    ([{"image_id": 0, "keypoints": [1.0, 1.0, 0.0] * 17}], "shoulders and hips are never seen"),
    ([{"image_id": 0, "keypoints": [1.0, float("nan"), 2.0] * 17}], "finite"),
    ([], "non-empty list"),
    ({"frames": []}, "no frames"),
    ({"frames": [{"landmarks": [[0.5, 0.5]] * 32}]}, "33 landmarks"),
    ({"frames": [{"landmarks": [[0.5, "x"]] * 33}]}, "finite numbers"),
    ({"frames": [{"landmarks": None}]}, "shoulders and hips are never seen"),
    ({"frames": [], "fps": -1}, "no frames|fps"),
])
def test_json_malformed(tmp_path, content, message):
    path = tmp_path / "pose.json"
    path.write_text(json.dumps(content))
    with pytest.raises(InputError, match=message):
        load_clip(path)


def test_unreadable_and_unknown_files(tmp_path):
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(InputError, match="not readable JSON"):
        load_clip(tmp_path / "x.json")
    (tmp_path / "x.txt").write_text("hello")
    with pytest.raises(InputError, match="not a motion file"):
        load_clip(tmp_path / "x.txt")
    with pytest.raises(InputError, match="does not exist"):
        load_clip(tmp_path / "missing.bvh")
    with pytest.raises(InputError, match="no OpenPose"):
        load_clip(tmp_path / "empty_dir" if (tmp_path / "empty_dir").mkdir() is None else tmp_path)


@pytest.mark.parametrize("name", ["deep.json", "openpose/deep_keypoints.json"])
def test_json_nested_too_deep_is_refused_in_one_line(tmp_path, name):
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("[" * 100_000)  # deeper than the JSON parser's recursion limit
    with pytest.raises(InputError, match="not readable JSON"):
        load_clip(path if name == "deep.json" else path.parent)


def test_a_retarget_file_nested_too_deep_is_refused(tmp_path):
    from flexiclip.mocap.retarget_file import read_retarget

    for suffix in (".json", ".yaml"):
        path = tmp_path / f"retarget{suffix}"
        path.write_text("[" * 100_000)
        with pytest.raises(InputError, match="not readable"):
            read_retarget(path)
