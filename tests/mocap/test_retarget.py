"""Retargeting onto named parts: exact turns, bone lengths, planes, views, root, overrides, range."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from flexiclip.errors import InputError
from flexiclip.mocap.accuracy import follow_error
from flexiclip.mocap.clip import sample_clip
from flexiclip.mocap.key_poses import clip_key_poses, parse_range
from flexiclip.mocap.library import CLIPS_DIR
from flexiclip.mocap.load import load_clip
from flexiclip.mocap.retarget import retarget
from flexiclip.mocap.retarget_file import read_retarget
from flexiclip.rig.body_labels import body_of
from flexiclip.rig.human_template import COCO_EDGES
from flexiclip.rig.rig import Rig
from flexiclip.rig.rig_json import load_rig_json

from tests._support.cliparts import EXAMPLES
from tests._support.mocap import arm_swing_poses, write_bvh

FRAMES = 9
#: An AniClipart-layout human (indices as AniClipart writes them), front view, 128 px.
HUMAN = np.array([[64, 20], [76, 36], [52, 36], [84, 52], [44, 52], [88, 68], [40, 68], [72, 70], [56, 70],
                  [74, 92], [54, 92], [75, 114], [53, 114]], dtype=np.float64)


def human():
    rig = Rig(HUMAN.copy(), np.array(COCO_EDGES))
    return rig, body_of(rig)


def pip():
    rig = load_rig_json(EXAMPLES / "pip_rig.json", 128)
    return rig, body_of(rig)


def angle(p, a, b):
    v = p[..., b, :] - p[..., a, :]
    return np.arctan2(v[..., 1], v[..., 0])


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


@pytest.fixture(scope="module")
def swing(tmp_path_factory):
    return write_bvh(tmp_path_factory.mktemp("bvh") / "swing.bvh", arm_swing_poses(FRAMES))


@pytest.mark.parametrize("rig_of, shoulder, elbow", [(human, 1, 3), (pip, 3, 5)])
@pytest.mark.parametrize("family, prefix, order", [("mixamo", "mixamorig:", "ZXY"), ("cmu", "", "XYZ"),
                                                   ("rokoko", "", "YXZ")])
@pytest.mark.parametrize("directions", ["absolute", "relative"])
def test_an_arm_turning_by_a_known_angle_turns_the_rig_exactly(tmp_path, rig_of, shoulder, elbow, family, prefix,
                                                                order, directions):
    # the clip's left upper arm turns from -70 deg by +60 deg about the forward axis: seen from the
    # front with y down, its direction is -(-70 + 60 i / (N - 1)) deg
    rig, body = rig_of()
    path = write_bvh(tmp_path / "c.bvh", arm_swing_poses(FRAMES), family=family, prefix=prefix, order=order)
    clip = sample_clip(load_clip(path), FRAMES)
    poses = retarget(clip, rig.keypoints, body, {"directions": directions}).poses
    clip_angle = -np.radians(-70.0 + 60.0 * np.arange(FRAMES) / (FRAMES - 1))
    if directions == "absolute":
        np.testing.assert_allclose(wrap(angle(poses, shoulder, elbow) - clip_angle), 0.0, atol=1e-6)
    else:
        turn = wrap(angle(poses, shoulder, elbow) - angle(rig.keypoints, shoulder, elbow))
        np.testing.assert_allclose(turn, clip_angle - clip_angle[0], atol=1e-6)
        np.testing.assert_allclose(poses[0], rig.keypoints, atol=1e-9)  # frame 0 is the drawing
    edges = np.asarray(rig.edges)
    limb = {i for p in body.parts if p.label in ("arm", "leg") for i in p.chain}
    for a, b in edges:
        if a in limb or b in limb:
            lengths = np.linalg.norm(poses[:, a] - poses[:, b], axis=1)
            np.testing.assert_allclose(lengths, np.linalg.norm(rig.keypoints[a] - rig.keypoints[b]), atol=1e-9)
    assert follow_error(poses, rig.keypoints, body, clip, relative=directions == "relative").error < 1e-6


def test_absolute_directions_point_where_the_clip_points(swing):
    rig, body = human()
    clip = sample_clip(load_clip(swing), FRAMES)
    poses = retarget(clip, rig.keypoints, body, {"directions": "absolute"}).poses
    v = clip.joints["left_elbow"] - clip.joints["left_shoulder"]
    want = np.arctan2(-v[:, 1], v[:, 0])  # frontal: x = X (the character's left), y = -Y
    np.testing.assert_allclose(wrap(angle(poses, 1, 3) - want), 0.0, atol=1e-6)
    assert follow_error(poses, rig.keypoints, body, clip, relative=False).error < 1e-6


def test_a_back_view_mirrors_the_turns(swing):
    rig, body = human()
    clip = sample_clip(load_clip(swing), FRAMES)
    rel = {"directions": "relative"}
    front = retarget(clip, rig.keypoints, body, rel).poses
    back = retarget(clip, rig.keypoints, dataclasses.replace(body, view="back"), rel).poses
    turn = lambda p: wrap(angle(p, 1, 3) - angle(rig.keypoints, 1, 3))  # noqa: E731
    np.testing.assert_allclose(turn(back), -turn(front), atol=1e-9)


def test_the_root_follows_the_hips_scaled_by_leg_length(swing):
    rig, body = human()
    clip = sample_clip(load_clip(swing), FRAMES)
    result = retarget(clip, rig.keypoints, body)
    # the synthetic skeleton's thigh and shin are 42 and 40 units; the drawing's legs are measured
    legs = [np.linalg.norm(HUMAN[a] - HUMAN[b]) for a, b in ((7, 9), (9, 11), (8, 10), (10, 12))]
    assert result.root_scale == pytest.approx(sum(legs) / (2 * (42 + 40)), rel=1e-6)
    hips = result.poses[:, [7, 8]].mean(axis=1)
    # the hips sink 4 units over the clip (y down on screen); the torso turns about them
    np.testing.assert_allclose(hips[-1] - hips[0], [0.0, 4.0 * result.root_scale], atol=1e-6)


def test_a_forward_punch_lies_on_its_pca_plane():
    rig, body = human()
    clip = sample_clip(load_clip(CLIPS_DIR / "punch.bvh"), 24)
    result = retarget(clip, rig.keypoints, body)
    planes = {(s.part, s.clip): s.plane for s in result.segments}
    assert planes[("left arm", ("left_elbow", "left_wrist"))] == "pca"
    assert planes[("left leg", ("left_hip", "left_knee"))] == "frontal"
    # on the PCA (sagittal) plane, forward shown outwards (the viewer's right for a left arm), the
    # forearm unfolds from 70 deg above forward (-70 deg with y down) to forward (0 deg)
    forearm = np.degrees(angle(result.poses, 3, 5))
    assert forearm[0] == pytest.approx(-70.0, abs=1e-6) and -5 < forearm.max() < 5  # the lean tips it a little
    frontal = retarget(clip, rig.keypoints, body, {"planes": {"left arm": "frontal"}})
    assert {s.plane for s in frontal.segments if s.part == "left arm"} == {"frontal"}


def test_overrides_drop_and_remap_bones(swing):
    rig, body = human()
    clip = sample_clip(load_clip(swing), FRAMES)
    dropped = retarget(clip, rig.keypoints, body, {"bones": [{"rig": [1, 3], "clip": None}]})
    assert ("left_shoulder", "left_elbow") not in {s.clip for s in dropped.segments}
    np.testing.assert_allclose(angle(dropped.poses, 1, 3), angle(rig.keypoints, 1, 3), atol=1e-9)
    swapped = load_clip(swing, {"left_shoulder": "RightArm", "left_elbow": "RightForeArm"})
    assert swapped.names["left_shoulder"] == "RightArm"
    np.testing.assert_allclose(swapped.joints["left_shoulder"], load_clip(swing).joints["right_shoulder"])


def test_retarget_file_yaml_json_and_errors(tmp_path):
    (tmp_path / "r.yaml").write_text("planes:\n  left arm: pca\nbones:\n  - rig: [1, 3]\n    clip: null\n"
                                     "root_scale: 0\ndirections: absolute\n")
    got = read_retarget(tmp_path / "r.yaml")
    assert got["planes"] == {"left arm": "pca"} and got["bones"][0]["clip"] is None
    assert got["root_scale"] == 0.0 and got["directions"] == "absolute"
    (tmp_path / "r.json").write_text(json.dumps({"joints": {"left_elbow": "LeftForeArm"}}))
    assert read_retarget(tmp_path / "r.json")["joints"] == {"left_elbow": "LeftForeArm"}
    for bad in ({"planes": {"left arm": "diagonal"}}, {"joints": {"elbow": "x"}}, {"colour": 1},
                {"bones": [{"rig": [1]}]}, {"root_scale": -1}, {"directions": "sideways"}):
        (tmp_path / "bad.json").write_text(json.dumps(bad))
        with pytest.raises(InputError, match="retarget file"):
            read_retarget(tmp_path / "bad.json")
    (tmp_path / "bad.yaml").write_text("planes: [unclosed\n")
    with pytest.raises(InputError, match="not readable YAML"):
        read_retarget(tmp_path / "bad.yaml")


def test_a_written_retarget_json_reads_back_and_gives_the_same_poses(tmp_path, swing):
    rig, body = human()
    _, poses, _, doc = clip_key_poses(swing, rig.keypoints, body, frames=FRAMES)
    (tmp_path / "retarget.json").write_text(json.dumps(doc))
    _, again, _, _ = clip_key_poses(swing, rig.keypoints, body, frames=FRAMES,
                                    retarget_file=tmp_path / "retarget.json")
    np.testing.assert_allclose(again, poses, atol=1e-9)
    assert doc["clip"]["frames"] == FRAMES and doc["clip"]["family"] == "mixamo"


def test_motion_range_picks_that_part_of_the_clip(tmp_path):
    rig, body = human()
    path = write_bvh(tmp_path / "long.bvh", arm_swing_poses(31), fps=10.0)  # 3 s
    times, part, clip, _ = clip_key_poses(path, rig.keypoints, body, frames=5, motion_range="1:2")
    np.testing.assert_allclose(times, [0, 0.25, 0.5, 0.75, 1.0])
    # the arm turns 2 deg per clip frame from -70 deg (60 deg over 30 frames): 1 s from 1 s at 10 fps
    # is clip frames 10 to 20, -50 to -30 deg, i.e. 50 to 30 deg on screen (y down)
    np.testing.assert_allclose(np.degrees(angle(part, 1, 3)), [50, 45, 40, 35, 30], atol=1e-6)
    whole = sample_clip(load_clip(path), 5)
    np.testing.assert_allclose(whole.joints["left_elbow"][-1], load_clip(path).joints["left_elbow"][-1])
    np.testing.assert_allclose(clip.joints["left_elbow"][0], load_clip(path).joints["left_elbow"][10], atol=1e-9)


@pytest.mark.parametrize("text", ["2", "3:1", "a:b", "-1:2", "1:1", "0:nan"])
def test_bad_ranges(text):
    with pytest.raises(InputError, match="--motion-range"):
        parse_range(text)


def test_a_range_beyond_the_clip_is_refused(swing):
    with pytest.raises(InputError, match="outside the clip"):
        sample_clip(load_clip(swing), 5, 0.0, 99.0)
    assert parse_range(":1.5") == (None, 1.5) and parse_range("0.5:") == (0.5, None)


def test_a_rig_without_parts_is_refused(swing):
    rig = Rig(HUMAN.copy(), np.array(COCO_EDGES), parts=[], names=[None] * 13)
    with pytest.raises(InputError, match="maps onto this rig's parts|none of the clip"):
        clip_key_poses(swing, rig.keypoints, body_of(rig), frames=5)


def test_still_rig_error_and_ratio(swing):
    rig, body = human()
    clip = sample_clip(load_clip(swing), FRAMES)
    still = np.repeat(rig.keypoints[None], FRAMES, axis=0)
    for relative in (False, True):
        err = follow_error(still, rig.keypoints, body, clip, relative=relative)
        assert err.error == pytest.approx(err.still) and err.ratio == pytest.approx(1.0) and err.still > 5
    followed = retarget(clip, rig.keypoints, body).poses
    assert follow_error(followed, rig.keypoints, body, clip).ratio < 1e-6


def test_bundled_clips_parse(tmp_path):
    for path in sorted(Path(CLIPS_DIR).glob("*.bvh")):
        clip = load_clip(path)
        assert clip.frames == 60 and clip.family == "mixamo"


def _pelvis_hip_rig(tmp_path):
    # a front-view figure whose legs hang from the pelvis through hips drawn down and out of it
    # (as a silhouette's skeleton places them), 128 px
    names = ["neck", "head", "pelvis", "left_hip", "left_knee", "left_ankle", "right_hip", "right_knee",
             "right_ankle"]
    kp = [[64, 40], [64, 16], [64, 70], [74, 80], [76, 98], [77, 116], [54, 80], [52, 98], [51, 116]]
    parts = [{"label": "head", "side": None, "chain": [1], "base": [0]},
             {"label": "torso", "side": None, "chain": [0], "base": [2]},
             {"label": "leg", "side": "left", "chain": [3, 4, 5], "base": [2]},
             {"label": "leg", "side": "right", "chain": [6, 7, 8], "base": [2]}]
    edges = [[0, 1], [2, 0], [2, 3], [3, 4], [4, 5], [2, 6], [6, 7], [7, 8]]
    path = tmp_path / "rig.json"
    path.write_text(json.dumps({"format": "flexiclip-rig", "version": 1, "size": 128, "keypoints": kp,
                                "edges": edges, "layers": [], "names": names, "parts": parts}), encoding="utf-8")
    rig = load_rig_json(path, 128)
    return rig, body_of(rig)


def test_absolute_directions_leave_the_hips_as_drawn_and_turn_the_thighs(tmp_path, swing):
    # a clip's pelvis → hip bone points sideways; pointing the drawing's (down and out) that way
    # lifts the legs into a squat. The girdle stays as drawn, turning with the spine; the thigh
    # below it points where the clip's thigh points. Mapped in the retarget file, it follows the clip.
    rig, body = _pelvis_hip_rig(tmp_path)
    clip = sample_clip(load_clip(swing), FRAMES)
    result = retarget(clip, rig.keypoints, body, {"directions": "absolute"})
    assert ("pelvis", "left_hip") not in {s.clip for s in result.segments}
    poses, kp = result.poses, rig.keypoints
    spine = angle(poses, 2, 0) - angle(kp, 2, 0)
    for hip in (3, 6):
        np.testing.assert_allclose(wrap(angle(poses, 2, hip) - angle(kp, 2, hip) - spine), 0.0, atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(poses[:, hip] - poses[:, 2], axis=1),
                                   np.linalg.norm(kp[hip] - kp[2]), atol=1e-9)
    v = clip.joints["left_knee"] - clip.joints["left_hip"]
    np.testing.assert_allclose(wrap(angle(poses, 3, 4) - np.arctan2(-v[:, 1], v[:, 0])), 0.0, atol=1e-6)
    mapped = {"directions": "absolute", "bones": [{"rig": [2, 3], "clip": ["pelvis", "left_hip"]}]}
    follows = retarget(clip, rig.keypoints, body, mapped).poses
    g = clip.joints["left_hip"] - clip.joints["pelvis"]
    np.testing.assert_allclose(wrap(angle(follows, 2, 3) - np.arctan2(-g[:, 1], g[:, 0])), 0.0, atol=1e-6)
