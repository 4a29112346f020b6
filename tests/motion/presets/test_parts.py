"""parts: ``--part`` spellings, the documented choice of the part ``wave``/``nod`` move and the pair
``flap`` beats, the motions a body fits, and every refusal's one-line message."""

from __future__ import annotations

import numpy as np
import pytest

from flexiclip.errors import InputError
from flexiclip.motion.presets.parts import (FLAP_LABELS, WAVE_LABELS, fitting_motions, parse_part, pick_part,
                                            pick_parts)
from flexiclip.motion.presets.posing import BodyFrame, body_frame
from flexiclip.rig.body import PART_LABELS, Body, BodyPart

UPRIGHT = BodyFrame(np.array([0.0, -1.0]), np.array([1.0, 0.0]), 100.0)


def _body(parts: list[BodyPart], num_keypoints: int, up: tuple[float, float] = (0.0, -1.0)) -> Body:
    return Body(parts=tuple(parts), names=(None,) * num_keypoints, view="front", orientation="upright", up=up)


def _arm(side: str | None, tip: int, label: str = "arm") -> BodyPart:
    return BodyPart(label, side, (tip,), (0,))


@pytest.mark.parametrize(("text", "want"), [
    ("left arm", ("arm", "left")), ("left_arm", ("arm", "left")), ("Left-Arm", ("arm", "left")),
    ("  RIGHT   wing ", ("wing", "right")), ("tail", ("tail", None)), ("arms", ("arm", None)),
    ("right_Legs", ("leg", "right")), ("antennas", ("antenna", None)), ("left-ear", ("ear", "left")),
])
def test_parse_part_reads_sides_separators_case_and_plurals(text: str, want: tuple[str, str | None]) -> None:
    assert parse_part(text) == want


def test_every_label_parses_bare_and_sided() -> None:
    for label in PART_LABELS:
        assert parse_part(label) == (label, None)
        assert parse_part(f"right {label}s") == (label, "right")


@pytest.mark.parametrize("text", ["", "   ", "left", "right ", "elbow", "left left arm", "s", "armss", "arm left",
                                  "army", "left heady", "tail!"])
def test_unknown_parts_are_one_line_input_errors_listing_the_labels(text: str) -> None:
    want = (f"--part {text!r}: unknown part; use one of {', '.join(PART_LABELS)}, "
            "optionally after left/right (e.g. 'left arm')")
    with pytest.raises(InputError) as err:
        parse_part(text)
    assert str(err.value) == want


def test_wave_picks_the_first_label_of_its_list_the_body_has() -> None:
    kp = np.array([[50.0, 50.0], [10.0, 10.0], [90.0, 90.0], [50.0, 5.0]])
    for k, label in enumerate(WAVE_LABELS):
        # every later label's part is higher: the list's order wins over height
        parts = [BodyPart(lab, None, (1 if j == k else 3,), (0,)) for j, lab in enumerate(WAVE_LABELS) if j >= k]
        picked = pick_part("wave", _body(parts, 4), kp, UPRIGHT)
        assert picked.label == label
    nod = pick_part("nod", _body([_arm(None, 3), BodyPart("head", None, (2,), (0,))], 4), kp, UPRIGHT)
    assert nod.label == "head"


def test_among_several_the_highest_tip_then_the_right_one_then_the_lower_index() -> None:
    kp = np.array([[50.0, 50.0], [20.0, 30.0], [80.0, 30.0], [80.0, 30.0004], [20.0, 29.0], [70.0, 30.0]])
    # heights along up = -y: tip 4 is the highest by 1 px
    assert pick_part("wave", _body([_arm("right", 2), _arm("left", 4)], 6), kp, UPRIGHT).tip == 4
    # equal heights: the character's right one, whichever comes first in the rig
    for order in ((1, 2), (2, 1)):
        parts = [_arm("left" if t == 1 else "right", t) for t in order]
        assert pick_part("wave", _body(parts, 6), kp, UPRIGHT).tip == 2
    # heights that round to the same 1e-3 px tie; the right one wins over a 4e-4 px higher left one
    assert pick_part("wave", _body([_arm("left", 2), _arm("right", 3)], 6), kp, UPRIGHT).tip == 3
    # same height, neither on the right: the lower keypoint index
    for order in ((5, 1), (1, 5)):
        assert pick_part("wave", _body([_arm(None, t) for t in order], 6), kp, UPRIGHT).tip == 1


def test_height_is_taken_along_the_bodys_own_up() -> None:
    """A figure lying on its side (up = +x): the arm further along +x is the higher one."""
    kp = np.array([[50.0, 50.0], [90.0, 60.0], [60.0, 10.0]])
    body = _body([_arm("left", 1), _arm("right", 2)], 3, up=(1.0, 0.0))
    frame = body_frame(body, kp)
    assert pick_part("wave", body, kp, frame).tip == 1
    assert pick_part("wave", _body(list(body.parts), 3), kp, UPRIGHT).tip == 2


def test_asked_part_wins_and_missing_ones_name_the_rigs_parts() -> None:
    kp = np.array([[50.0, 50.0], [20.0, 10.0], [80.0, 90.0], [50.0, 95.0]])
    parts = [_arm("left", 1), _arm("right", 2), BodyPart("tail", None, (3,), (0,))]
    body = _body(parts, 4)
    assert pick_part("wave", body, kp, UPRIGHT, part="right arm") is parts[1]
    assert pick_part("wave", body, kp, UPRIGHT, part="Tail") is parts[2]
    assert pick_part("wave", body, kp, UPRIGHT, part="arms") is parts[0]  # both: the higher
    with pytest.raises(InputError) as err:
        pick_part("wave", body, kp, UPRIGHT, part="left wing")
    assert str(err.value) == ("--motion wave --part 'left wing': this rig has no such part "
                              "(its parts: left arm, right arm, tail)")
    with pytest.raises(InputError) as err:
        pick_part("nod", _body([], 4), kp, UPRIGHT, part="head")
    assert str(err.value) == "--motion nod --part 'head': this rig has no such part (its parts: none)"


def test_no_part_to_move_names_the_motions_that_fit() -> None:
    kp = np.array([[50.0, 50.0], [20.0, 50.0], [80.0, 50.0], [40.0, 90.0], [60.0, 90.0]])
    legs = [BodyPart("leg", "left", (3,), (0,)), BodyPart("leg", "right", (4,), (0,))]
    with pytest.raises(InputError) as err:
        pick_part("wave", _body(legs, 5), kp, UPRIGHT)
    assert str(err.value) == ("--motion wave: this rig has no arm, wing, tentacle, tail or fin "
                              "(its parts: left leg, right leg); motions that fit it: sway, jump, walk")
    ears = [BodyPart("ear", "left", (1,), (0,)), BodyPart("ear", "right", (2,), (0,)),
            BodyPart("tail", None, (3,), (0,))]
    with pytest.raises(InputError) as err:
        pick_part("nod", _body(ears, 5), kp, UPRIGHT)
    assert str(err.value) == ("--motion nod: this rig has no head (its parts: left ear, right ear, tail); "
                              "motions that fit it: sway, jump, wave, flap")
    with pytest.raises(InputError) as err:
        pick_part("wave", _body([], 5), kp, UPRIGHT)
    assert str(err.value).endswith("(its parts: none); motions that fit it: sway, jump")


def test_flap_takes_a_sided_pair_left_first_in_its_label_order() -> None:
    kp = np.array([[50.0, 50.0], [20.0, 40.0], [80.0, 40.0], [10.0, 40.0], [90.0, 40.0], [30.0, 40.0]])
    arms = [_arm("right", 2), _arm("left", 1)]
    wings = [_arm("left", 3, "wing"), _arm("right", 4, "wing")]
    body = _body([*arms, *wings, _arm("left", 5, "wing")], 6)
    left, right = pick_parts("flap", body, kp, UPRIGHT)
    assert (left.tip, right.tip) == (3, 4)  # wings before arms; the first left wing
    left, right = pick_parts("flap", body, kp, UPRIGHT, part="arm")
    assert (left.tip, right.tip) == (1, 2)
    left, right = pick_parts("flap", body, kp, UPRIGHT, part="right arms")  # the label only
    assert (left.tip, right.tip) == (1, 2)
    for k, label in enumerate(FLAP_LABELS):
        parts = [_arm(side, tip, lab) for lab in FLAP_LABELS[k:] for side, tip in (("left", 1), ("right", 2))]
        assert {p.label for p in pick_parts("flap", _body(parts, 6), kp, UPRIGHT)} == {label}


def test_the_sides_of_a_sided_pair_are_the_characters_not_the_viewers() -> None:
    """A figure facing the viewer has its left wing on the viewer's right: the labels decide, not the
    positions, and of two left wings the first in rig order (not the outermost) beats."""
    kp = np.array([[50.0, 50.0], [20.0, 40.0], [80.0, 40.0], [10.0, 40.0], [90.0, 40.0], [30.0, 40.0]])
    body = _body([_arm("right", 1, "wing"), _arm("left", 2, "wing"), _arm("left", 4, "wing")], 6)
    left, right = pick_parts("flap", body, kp, UPRIGHT)
    assert (left.tip, right.tip) == (2, 1)
    facing = _body([_arm("right", 3, "fin"), _arm("left", 4, "fin")], 6)
    left, right = pick_parts("flap", facing, kp, UPRIGHT)
    assert (left.side, right.side, left.tip, right.tip) == ("left", "right", 4, 3)


def test_unsided_parts_pair_across_the_body_axis_outermost_first() -> None:
    # the centre of the rest keypoints is x = 50 (their mean point, not the mean of every coordinate, ~125):
    # tips at 10 and 90 are the outermost on either side
    kp = np.array([[50.0, 200.0], [30.0, 200.0], [90.0, 200.0], [10.0, 200.0], [70.0, 200.0], [50.0, 200.0]])
    wings = [_arm(None, t, "wing") for t in (1, 2, 3, 4)]
    left, right = pick_parts("flap", _body(wings, 6), kp, UPRIGHT)
    assert (left.tip, right.tip) == (3, 2)
    # a lone left-sided wing and an unsided one: still paired by position
    mixed = [_arm("left", 3, "wing"), _arm(None, 2, "wing")]
    left, right = pick_parts("flap", _body(mixed, 6), kp, UPRIGHT)
    assert (left.tip, right.tip) == (3, 2)
    # across the lying figure's own right (+y when up = +x): the pair is found by that axis
    lying = np.array([[50.0, 50.0], [50.0, 10.0], [50.0, 90.0]])
    body = _body([_arm(None, 1, "fin"), _arm(None, 2, "fin")], 3, up=(1.0, 0.0))
    left, right = pick_parts("flap", body, lying, body_frame(body, lying))
    assert (left.tip, right.tip) == (1, 2)
    flipped = _body(list(body.parts), 3, up=(-1.0, 0.0))
    left, right = pick_parts("flap", flipped, lying, body_frame(flipped, lying))
    assert (left.tip, right.tip) == (2, 1)


@pytest.mark.parametrize("tips", [(1, 4), (2, 4), (3, 2), (2, 3), (3,), (1, 3)])
def test_parts_on_one_side_or_on_the_axis_are_no_pair(tips: tuple[int, ...]) -> None:
    # x: 1 and 4 right of the centre (the mean, 50), 2 on the axis (neither side), 3 on the left
    kp = np.array([[50.0, 50.0], [70.0, 40.0], [50.0, 40.0], [20.0, 40.0], [80.0, 40.0], [30.0, 60.0]])
    if tips == (1, 3):  # control: one on each side pairs
        assert len(pick_parts("flap", _body([_arm(None, t) for t in tips], 6), kp, UPRIGHT)) == 2
        return
    body = _body([_arm(None, t) for t in tips], 6)
    with pytest.raises(InputError) as err:
        pick_parts("flap", body, kp, UPRIGHT)
    names = ", ".join(["arm"] * len(tips))
    assert str(err.value) == ("--motion flap: this rig has no mirror pair of wings or arms "
                              f"(its parts: {names}); motions that fit it: sway, jump, wave")


def test_flap_with_an_asked_part_that_is_missing_or_unpaired() -> None:
    kp = np.array([[50.0, 50.0], [20.0, 40.0], [80.0, 40.0]])
    body = _body([_arm("left", 1), _arm("right", 2)], 3)
    with pytest.raises(InputError) as err:
        pick_parts("flap", body, kp, UPRIGHT, part="wings")
    assert str(err.value) == ("--motion flap --part 'wings': this rig has no such part "
                              "(its parts: left arm, right arm)")
    one = _body([_arm("left", 1), _arm("right", 2, "wing")], 3)
    with pytest.raises(InputError) as err:
        pick_parts("flap", one, kp, UPRIGHT, part="wing")  # the arm would pair, but only wings were asked
    assert str(err.value).startswith("--motion flap: this rig has no mirror pair")


def test_fitting_motions_follow_the_parts_in_a_fixed_order() -> None:
    def fits(*parts: tuple[str, str | None]) -> list[str]:
        return fitting_motions(_body([BodyPart(lab, side, (1,), (0,)) for lab, side in parts], 2))

    assert fits() == ["sway", "jump"]
    for label in WAVE_LABELS:
        assert fits((label, None)) == ["sway", "jump", "wave"]
    assert fits(("head", None)) == ["sway", "jump", "wave", "nod"]  # the head greets
    for label in FLAP_LABELS:
        assert fits((label, "left"), (label, "right"))[:4] == ["sway", "jump", "wave", "flap"] or label == "ear"
    assert fits(("ear", "left"), ("ear", "right")) == ["sway", "jump", "flap"]  # an ear flaps, never waves
    assert fits(("arm", "left"), ("wing", "right")) == ["sway", "jump", "wave"]  # no pair of one label
    assert fits(("arm", "left"), ("arm", "left")) == ["sway", "jump", "wave"]
    assert fits(("leg", "left")) == ["sway", "jump"]
    assert fits(("leg", None), ("leg", None)) == ["sway", "jump", "walk"]
    assert fits(("head", None), ("arm", "left"), ("arm", "right"), ("leg", "left"), ("leg", "right"),
                ("leg", None)) == ["sway", "jump", "wave", "flap", "nod", "walk"]
    assert fits(("antenna", None), ("neck", None), ("torso", None)) == ["sway", "jump"]
