"""Each joint-name family maps onto the canonical joints; prefixes and sides."""

from __future__ import annotations

import pytest

from flexiclip.mocap.joint_names import LAYOUTS, family_of, match_names, split_name

LIMBS = {"left_shoulder", "left_elbow", "left_wrist", "left_hip", "left_knee", "left_ankle",
         "right_shoulder", "right_elbow", "right_wrist", "right_hip", "right_knee", "right_ankle"}


def side_names(pattern: dict[str, str], sides=(("Left", "left"), ("Right", "right"))) -> list[str]:
    return [v.format(S=s) for v in pattern.values() for s, _ in sides]


MIXAMO = {"clav": "{S}Shoulder", "left_shoulder": "{S}Arm", "left_elbow": "{S}ForeArm", "left_wrist": "{S}Hand",
          "left_hip": "{S}UpLeg", "left_knee": "{S}Leg", "left_ankle": "{S}Foot", "left_foot": "{S}ToeBase"}
CMU = {"left_shoulder": "{S}Shoulder", "left_elbow": "{S}Elbow", "left_wrist": "{S}Wrist", "left_hip": "{S}Hip",
       "left_knee": "{S}Knee", "left_ankle": "{S}Ankle"}
ROKOKO = {"clav": "{S}Shoulder", "left_shoulder": "{S}UpperArm", "left_elbow": "{S}LowerArm", "left_wrist": "{S}Hand",
          "left_hip": "{S}Thigh", "left_knee": "{S}Shin", "left_ankle": "{S}Foot", "left_foot": "{S}Toe"}


def expect(pattern: dict[str, str], prefix: str = "") -> dict[str, str]:
    out = {}
    for key, v in pattern.items():
        if key == "clav":
            continue
        for s, side in (("Left", "left"), ("Right", "right")):
            out[key.replace("left", side)] = prefix + v.format(S=s)
    return out


@pytest.mark.parametrize("pattern, family", [(MIXAMO, "mixamo"), (CMU, "cmu"), (ROKOKO, "rokoko")])
@pytest.mark.parametrize("prefix", ["", "mixamorig:", "mixamorig1:"])
def test_each_family_maps_its_limbs(pattern, family, prefix):
    names = [prefix + n for n in ("Hips", "Spine", "Neck", "Head", *side_names(pattern))]
    got = match_names(names)
    for canonical, source in expect(pattern, prefix).items():
        assert got[canonical] == source, canonical
    assert got["pelvis"] == prefix + "Hips" and got["head"] == prefix + "Head"
    assert family_of(got) == family


def test_mixamo_shoulder_is_the_clavicle_and_is_not_used():
    got = match_names(["Hips", *side_names(MIXAMO)])
    assert got["left_shoulder"] == "LeftArm" and "LeftShoulder" not in got.values()


def test_asf_and_biped_names():
    asf = ["root", "lowerback", "upperneck", "head", "lhumerus", "lradius", "lwrist", "lfemur", "ltibia", "lfoot",
           "ltoes", "rhumerus", "rradius", "rwrist", "rfemur", "rtibia", "rfoot"]
    got = match_names(asf)
    assert (got["left_shoulder"], got["left_elbow"], got["left_wrist"]) == ("lhumerus", "lradius", "lwrist")
    assert (got["left_hip"], got["left_knee"], got["left_ankle"], got["left_foot"]) == ("lfemur", "ltibia", "lfoot",
                                                                                        "ltoes")
    assert got["right_knee"] == "rtibia" and family_of(got) == "asf"
    biped = ["Bip01 Pelvis", "Bip01 L UpperArm", "Bip01 L Forearm", "Bip01 L Hand", "Bip01 L Thigh", "Bip01 L Calf",
             "Bip01 L Foot"]
    got = match_names(biped)
    assert (got["left_shoulder"], got["left_elbow"], got["left_knee"]) == ("Bip01 L UpperArm", "Bip01 L Forearm",
                                                                           "Bip01 L Calf")


@pytest.mark.parametrize("name, expected", [
    ("mixamorig:LeftForeArm", ("left", "forearm")), ("upperarm_r", ("right", "upperarm")),
    ("L_Elbow", ("left", "elbow")), ("RightHand_end", ("right", "hand_end")), ("Hips", (None, "hips")),
    ("mixamorig_RightUpLeg", ("right", "upleg")), ("LHipJoint", (None, "lhipjoint")),
])
def test_split_name(name, expected):
    assert split_name(name) == expected


def test_2d_layouts_put_the_limbs_at_their_documented_indices():
    assert LAYOUTS["body_25"][5:8] == ("left_shoulder", "left_elbow", "left_wrist")
    assert LAYOUTS["coco_18"][11:14] == ("left_hip", "left_knee", "left_ankle")
    assert LAYOUTS["coco_17"][5] == "left_shoulder" and LAYOUTS["coco_17"][16] == "right_ankle"
    assert LAYOUTS["mediapipe_33"][11] == "left_shoulder" and LAYOUTS["mediapipe_33"][28] == "right_ankle"
    assert len(LAYOUTS["body_25"]) == 25 and len(LAYOUTS["mediapipe_33"]) == 33
    for layout in LAYOUTS.values():
        assert LIMBS <= set(layout)


def test_cmu_bvh_conversion_and_other_public_skeletons():
    # the CMU database's BVH conversions (Mixamo-like names, with LHipJoint, LowerBack, Neck1, ...)
    cmu_bvh = ["Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "LeftToeBase_end", "LowerBack",
               "Spine", "Spine1", "Neck", "Neck1", "Head", "Head_end", "LeftShoulder", "LeftArm", "LeftForeArm",
               "LeftHand", "LeftFingerBase", "LeftHandIndex1", "LThumb", "RightArm", "RightForeArm", "RightHand",
               "RightUpLeg", "RightLeg", "RightFoot"]
    got = match_names(cmu_bvh)
    assert (got["left_shoulder"], got["left_elbow"], got["left_wrist"], got["left_hand"]) == (
        "LeftArm", "LeftForeArm", "LeftHand", "LeftHandIndex1")
    assert (got["left_hip"], got["left_knee"], got["left_ankle"]) == ("LeftUpLeg", "LeftLeg", "LeftFoot")
    assert got["head"] == "Head_end" and got["neck"] == "Neck"
    # a game-style skeleton with side suffixes (Bandai Namco's motion dataset style)
    suffixed = ["Hips", "Spine", "Chest", "Neck", "Head", "Shoulder_L", "UpperArm_L", "LowerArm_L", "Hand_L",
                "UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L"]
    got = match_names(suffixed)
    assert (got["left_shoulder"], got["left_elbow"], got["left_wrist"]) == ("UpperArm_L", "LowerArm_L", "Hand_L")
    assert (got["left_hip"], got["left_knee"], got["left_ankle"], got["left_foot"]) == (
        "UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L")
