"""whole_body: base-less legs and arms, a spur on a planted leg, parts on the body axis of a side view, and the
5 % bound of a knee's rest bend."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexiclip.motion.presets.posing import body_frame
from flexiclip.motion.presets.whole_body import jump_beats, leg_sets, sway_beats, walk_beats
from flexiclip.rig.body import Body, BodyPart

from tests.motion.presets.test_whole_body import ARMS, LEGS, _body, _figure


def _rigid_with(rest: np.ndarray, pose: np.ndarray, a: int, b: int, points: list[int]) -> np.ndarray:
    """``rest[points]`` moved as the bone ``a → b`` moved (a turn and a shift)."""
    r, d = rest[b] - rest[a], pose[b] - pose[a]
    angle = math.atan2(r[0] * d[1] - r[1] * d[0], float(r @ d))
    c, s = math.cos(angle), math.sin(angle)
    return (rest[points] - rest[a]) @ np.array([[c, s], [-s, c]]) + pose[a]


@pytest.mark.parametrize("bones", [1, 2])
@pytest.mark.parametrize("view", ["side", "front"])
def test_a_leg_or_an_arm_without_a_base_moves_with_the_body(view: str, bones: int) -> None:
    """The rig's root labelled a leg or an arm (legs of one or two bones): the arm moves with the body, unturned;
    the leg is neither stepped nor planted: it moves with the body's lift in a walk or a jump, and a one-keypoint
    leg stays put in a sway (its lift is 0)."""
    kp, edges = _figure()
    if bones == 1:
        kp, edges = kp[[0, 1, 2, 4, 6, 7, 8, 9, 10]], np.array([[0, 1], [1, 2], [2, 3], [2, 4], [1, 5], [5, 6],
                                                               [1, 7], [7, 8]])
        legs = [BodyPart("leg", "right", (3,), ()), BodyPart("leg", "left", (4,), (2,))]
        arm_keys, leg_keys = [5, 6], [3]
    else:
        legs = [BodyPart("leg", "right", (3, 4), ()), LEGS[1]]
        arm_keys, leg_keys = [7, 8], [3, 4]
    arms = [BodyPart("arm", "right", tuple(arm_keys), ()),
            BodyPart("arm", "left", (7, 8) if bones == 1 else (9, 10), (1,))]
    body = Body(parts=(BodyPart("head", None, (0,), (1,)), *arms, *legs), names=(None,) * len(kp), view=view,
                orientation="upright", up=(0.0, -1.0), facing="right" if view == "side" else None)
    frame = body_frame(body, kp)
    for motion in (walk_beats, jump_beats, sway_beats) if bones == 1 else (walk_beats, jump_beats):
        for pose, _ in motion(kp, body, edges, frame, legs, arms, 1.0, 1.0):
            np.testing.assert_allclose(pose[arm_keys], _rigid_with(kp, pose, 0, 1, arm_keys), atol=1e-9)
            lift = np.zeros(2) if motion is sway_beats else pose[1] - kp[1]
            np.testing.assert_allclose(pose[leg_keys], kp[leg_keys] + lift, atol=1e-9, err_msg=motion.__name__)


def test_a_spur_on_a_planted_leg_keeps_its_offset_from_the_hip_in_a_sway() -> None:
    kp, edges = _figure()
    kp = np.vstack([kp, [[44.0, 72.0]]])  # a spur hanging from the right knee (3), off the leg's chain
    edges = np.vstack([edges, [[3, 11]]])
    body = _body(kp)
    beats = sway_beats(kp, body, edges, body_frame(body, kp), LEGS, ARMS, 1.0, 1.0)
    for pose, _ in beats[1:-1]:
        assert float(np.linalg.norm(pose[2] - kp[2])) > 1.0  # the hip moved with the rock
        np.testing.assert_allclose(pose[11] - pose[2], kp[11] - kp[2], atol=1e-9)


@pytest.mark.parametrize("facing", ["left", "right"])
def test_parts_on_the_body_axis_of_a_side_view_take_their_side_from_the_facing(facing: str) -> None:
    """A jump's arm along the axis rises towards the facing; three legs, one on the axis, split into sets."""
    kp, edges = _figure()
    kp[7], kp[8], kp[9], kp[10] = [50.0, 15.0], [50.0, 5.0], [50.0, 17.0], [50.0, 7.0]  # both arms straight up
    body = _body(kp, "side", facing)
    frame = body_frame(body, kp)
    assert float(kp.mean(axis=0)[0]) == 50.0  # the axis: x = 50
    out = 1.0 if facing == "right" else -1.0
    crouched = jump_beats(kp, body, edges, frame, LEGS, ARMS, 1.0, 1.0)[1][0]
    for arm in ARMS:  # 15° back from straight up (90° of elevation) on the facing's side: 75°
        d = crouched[arm.chain[0]] - crouched[1]
        assert math.degrees(math.atan2(-d[1], d[0] * out)) == pytest.approx(75.0), arm.side
    legs = [BodyPart("leg", None, (k,), (2,)) for k in (4, 6)] + [BodyPart("leg", None, (0,), (2,))]
    a, b = leg_sets(kp, legs, frame, body)
    assert sorted(a + b) == [0, 1, 2] and a and b


def test_a_knee_exactly_5_percent_off_the_line_bends_forwards() -> None:
    """Off the hip → ankle line by exactly 5 % of its length (1 px of 20, exact in floats), backwards or
    forwards: not bent at rest, so both bend forwards."""
    kp, edges = _figure()
    kp[2] = [50.0, 50.0]
    for knee, ankle, side in ((3, 4, -1.0), (5, 6, 1.0)):  # both legs straight down, the knees 1 px either way
        kp[ankle] = [50.0, 70.0]
        kp[knee] = [50.0 + side, 60.0]
    for knee, ankle in ((3, 4), (5, 6)):
        axis = kp[ankle] - kp[2]
        n = np.array([-axis[1], axis[0]])
        assert abs(float((kp[knee] - kp[2]) @ n) / float(np.linalg.norm(axis)) ** 2) == 0.05
    for facing, forward in (("left", -1.0), ("right", 1.0)):
        body = _body(kp, "side", facing)
        crouched = jump_beats(kp, body, edges, body_frame(body, kp), LEGS, ARMS, 1.0, 1.0)[1][0]
        for knee, ankle in ((3, 4), (5, 6)):
            assert (crouched[knee, 0] - crouched[ankle, 0]) * forward > 0.5, (facing, knee)
