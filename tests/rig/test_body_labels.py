"""Body labels inferred on the repo's cliparts: what an animator would call each chain.

The expected labels were written from the drawings (``flexiclip prepare`` →
``mesh.png``): Pip, the girl and the robot face the viewer (their left arm on
the viewer's right); the dog and the bird are seen from the side, facing right;
the octopus faces the viewer; the teacup is no creature, so its labels are
uncertain.
"""

from __future__ import annotations

import dataclasses

from functools import cache

import numpy as np
import pytest

from flexiclip.clipart.load import load
from flexiclip.rig.body import Body
from flexiclip.rig.body_labels import body_of
from flexiclip.rig.chain_features import merge_forks
from flexiclip.rig.label_positions import part_label_positions
from flexiclip.rig.limb_chains import limb_chains
from flexiclip.rig.rig import Rig

from tests._support.cliparts import BUNDLED

SIZE = 256

#: ``{clipart: {part name: (chain, base)}}``, every part of the body.
EXPECTED: dict[str, dict[str, tuple[tuple[int, ...], tuple[int, ...]]]] = {
    "pip": {"head": ((0,), (1,)), "torso": ((1,), (8,)), "left arm": ((3, 5, 7), (1,)),
            "right arm": ((2, 4, 6), (1,)), "left leg": ((10, 12), (8,)), "right leg": ((9, 11), (8,))},
    "girl": {"head": ((0,), (1,)), "torso": ((1,), (8,)), "left arm": ((3, 5, 7), (1,)),
             "right arm": ((2, 4, 6), (1,)), "left leg": ((10, 12), (8,)), "right leg": ((9, 11), (8,))},
    "robot": {"head": ((0,), (1,)), "torso": ((1,), (2,)), "left arm": ((6, 7, 8), (1,)),
              "right arm": ((3, 4, 5), (1,)), "left leg": ((11, 12), (2,)), "right leg": ((9, 10), (2,))},
    "octopus": {"head": ((0,), (1,)), "torso": ((1,), ()), "left tentacle": ((6, 7), (1,)),
                "left tentacle 2": ((8, 9), (1,)), "right tentacle": ((2, 3), (1,)),
                "right tentacle 2": ((4, 5), (1,))},
    "dog": {"head": ((1, 0), (2,)), "torso": ((3, 2), (4,)), "tail": ((5,), (4,)), "leg": ((6, 7), (2,)),
            "leg 2": ((8, 9), (2,)), "leg 3": ((10, 11), (4,)), "leg 4": ((12, 13), (4,))},
    "bird": {"head": ((0, 1), (2,)), "neck": ((2,), (3,)), "torso": ((3,), ()), "wing": ((5, 6, 7), (3,)),
             "wing 2": ((8, 9, 10), (3,)), "leg": ((11,), (3,)), "leg 2": ((12,), (3,)), "tail": ((4,), (3,))},
}
#: ``{clipart: (kind, view, orientation, facing)}``.
WHOLE = {
    "pip": ("human", "front", "upright", None), "girl": ("human", "front", "upright", None),
    "robot": ("human", "front", "upright", None), "octopus": ("octopus", "front", "upright", None),
    "dog": ("quadruped", "side", "upright", "right"), "bird": ("bird", "side", "upright", "right"),
}


@cache
def _loaded(name: str, auto: bool) -> tuple[Rig, np.ndarray]:
    clipart = load(BUNDLED[name].svg, size=SIZE, auto_rig_only=auto)
    return clipart.rig, clipart.alpha > 0.5


def _body(name: str, auto: bool = False) -> Body:
    """The labels inferred for a bundled clipart: those its rig.json stores are set aside."""
    rig, mask = _loaded(name, auto)
    return body_of(dataclasses.replace(rig, names=None, parts=None, labels_uncertain=None), mask, SIZE)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_the_bundled_rig_files_store_the_inferred_labels(name: str) -> None:
    rig, mask = _loaded(name, False)
    stored = body_of(rig, mask, SIZE)
    assert stored.source == "rig" and _named(stored) == _named(_body(name))


def _named(body: Body) -> dict[str, tuple[tuple[int, ...], tuple[int, ...]]]:
    """Parts by name, repeats numbered in rig order ("leg", "leg 2", ...)."""
    out: dict[str, tuple[tuple[int, ...], tuple[int, ...]]] = {}
    for p in body.parts:
        name, n = p.name, 1
        while name in out:
            n += 1
            name = f"{p.name} {n}"
        out[name] = (p.chain, p.base)
    return out


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_rig_json_cliparts_get_the_animators_labels(name: str) -> None:
    body = _body(name)
    assert body.source == "inferred" and body.confident, body.reason
    assert _named(body) == EXPECTED[name]
    assert (body.kind, body.view, body.orientation, body.facing) == WHOLE[name]


def test_human_keypoints_get_joint_names() -> None:
    names = _body("pip").names
    assert names[:4] == ("head", "neck", "right_shoulder", "left_shoulder")
    assert (names[7], names[8], names[12]) == ("left_wrist", "pelvis", "left_ankle")


def test_the_teacup_is_no_creature_and_says_so() -> None:
    body = _body("teacup")
    assert not body.confident and body.reason and "\n" not in body.reason
    assert body.part("head") is None


def test_without_a_silhouette_the_skeleton_alone_still_names_pip() -> None:
    rig, _ = _loaded("pip", False)
    assert _named(body_of(rig)) == EXPECTED["pip"]


def _tip_height(body: Body, rig: Rig, label: str) -> list[float]:
    """Heights of the tips of ``label`` parts, 0 at the lowest keypoint, 1 at the highest."""
    y = rig.keypoints[:, 1]
    return [float((y.max() - y[p.tip]) / (y.max() - y.min())) for p in body.find(label)]


@pytest.mark.parametrize("name,legs", [("pip", 2), ("girl", 2), ("robot", 2), ("dog", 4)])
def test_automatic_rigs_find_the_head_on_top_and_the_legs_at_the_bottom(name: str, legs: int) -> None:
    rig, _ = _loaded(name, True)
    body = _body(name, auto=True)
    assert rig.source == "auto" and body.orientation == "upright"
    assert len(body.find("head")) == 1 and _tip_height(body, rig, "head")[0] > 0.6
    assert len(body.find("leg")) == legs and max(_tip_height(body, rig, "leg")) < 0.1


def test_automatic_rigs_of_pip_and_the_girl_read_as_humans_facing_us() -> None:
    for name in ("pip", "girl"):
        body = _body(name, auto=True)
        assert (body.kind, body.view, body.confident) == ("human", "front", True), name
        left, right = body.part("arm", "left"), body.part("arm", "right")
        assert left is not None and right is not None
        rig, _ = _loaded(name, True)
        assert rig.keypoints[left.tip, 0] > rig.keypoints[right.tip, 0]  # the character's left: viewer's right


def test_automatic_octopus_has_four_tentacles_hanging_down() -> None:
    body = _body("octopus", auto=True)
    rig, _ = _loaded("octopus", True)
    assert body.kind == "octopus" and len(body.find("tentacle")) == 4
    assert max(_tip_height(body, rig, "tentacle")) < 0.1


def test_automatic_teacup_is_uncertain() -> None:
    body = _body("teacup", auto=True)
    assert not body.confident and "detached" in body.reason


def test_merge_forks_joins_a_beak_and_a_crest_with_their_neck() -> None:
    # body 0 with legs 1, 2 and tail 3; neck 4 -> head 5 with beak 6 and crest 7
    kp = np.array([[100, 100], [90, 150], [110, 150], [50, 100], [140, 80], [160, 60], [190, 60], [160, 30.0]])
    edges = np.array([[0, 1], [0, 2], [0, 3], [0, 4], [4, 5], [5, 6], [5, 7]])
    limbs = merge_forks(limb_chains(edges, 8), edges, kp)
    assert sorted(limb.chain for limb in limbs) == [(1,), (2,), (3,), (4, 5, 7, 6)]
    assert next(limb for limb in limbs if limb.chain[0] == 4).base == 0


def test_label_positions_put_each_name_on_its_part() -> None:
    rig, _ = _loaded("pip", False)
    body = _body("pip")
    spots = dict(part_label_positions(rig.keypoints, body))
    assert set(spots) == {p.name for p in body.parts}
    head_x, head_y = spots["head"]
    assert abs(head_x - 128) < 1 and 62 < head_y < 120  # between the head keypoint and the neck
    assert spots["left arm"][0] > 128 > spots["right arm"][0]


@pytest.mark.parametrize("length, arm, leg", [
    (2, ("left_elbow", "left_wrist"), ("left_knee", "left_ankle")),
    (3, ("left_shoulder", "left_elbow", "left_wrist"), ("left_hip", "left_knee", "left_ankle")),
    (4, ("left_shoulder", "left_elbow", "left_wrist", "left_hand"),
     ("left_hip", "left_knee", "left_ankle", "left_foot")),
])
def test_a_limb_of_four_points_ends_in_a_hand_or_a_foot(length: int, arm: tuple, leg: tuple) -> None:
    # a silhouette's skeleton runs to the finger and toe tips: four points on a leg are hip, knee,
    # ankle and foot (named from the tip as ankle, knee, hip, they shift the whole leg one joint up)
    from flexiclip.rig.body import BodyPart
    from flexiclip.rig.body_infer import part_names

    arm_ids, leg_ids = tuple(range(2, 2 + length)), tuple(range(2 + length, 2 + 2 * length))
    parts = [BodyPart("torso", None, (0,), (1,)), BodyPart("arm", "left", arm_ids, (0,)),
             BodyPart("leg", "left", leg_ids, (1,))]
    names = part_names(parts, 2 + 2 * length, human=True)
    assert tuple(names[i] for i in arm_ids) == arm
    assert tuple(names[i] for i in leg_ids) == leg
    assert names[1] == "pelvis"
