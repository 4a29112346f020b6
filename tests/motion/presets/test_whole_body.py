"""whole_body: ``walk``, ``jump`` and ``sway`` keep their documented angles, heights, planted feet and beats."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexiclip.motion.presets.posing import BodyFrame, body_frame, bone_elevation
from flexiclip.motion.presets.whole_body import jump_beats, leg_sets, sway_beats, walk_beats
from flexiclip.rig.body import Body, BodyPart
from flexiclip.rig.limb_chains import rotate_about

SHOULDER, PELVIS = np.array([50.0, 25.0]), np.array([50.0, 50.0])
BODY_KEYS = [0, 1, 2, 7, 8, 9, 10]  # everything but the legs
LEGS = [BodyPart("leg", "right", (3, 4), (2,)), BodyPart("leg", "left", (5, 6), (2,))]
ARMS = [BodyPart("arm", "right", (7, 8), (1,)), BodyPart("arm", "left", (9, 10), (1,))]


def _figure(arm_elevation: float = -30.0, knee: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A head, a neck, a pelvis, two two-bone legs (straight, or the knees ``knee`` px out of the
    hip → ankle line) and two two-bone arms whose upper arms point ``arm_elevation`` degrees above
    the horizontal."""
    e = math.radians(arm_elevation)
    kp = np.zeros((11, 2))
    kp[0], kp[1], kp[2] = [50.0, 10.0], SHOULDER, PELVIS
    for side, (k, a, el, h) in ((-1.0, (3, 4, 7, 8)), (1.0, (5, 6, 9, 10))):
        kp[k], kp[a] = [50.0 + side * (3.0 + knee), 70.0], [50.0 + side * 6.0, 90.0]
        kp[el] = SHOULDER + 14.0 * np.array([side * math.cos(e), -math.sin(e)])
        kp[h] = kp[el] + [side * 10.0, 6.0]
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [2, 5], [5, 6], [1, 7], [7, 8], [1, 9], [9, 10]])
    return kp, edges


def _body(kp: np.ndarray, view: str = "front", facing: str | None = None, legs: bool = True) -> Body:
    parts = [BodyPart("head", None, (0,), (1,)), BodyPart("torso", None, (2, 1), (2,)), *ARMS,
             *(LEGS if legs else [])]
    return Body(parts=tuple(parts), names=(None,) * len(kp), view=view, orientation="upright", up=(0.0, -1.0),
                facing=facing)


def _clockwise(angle: float) -> float:
    """The signed angle (atan2 of the cross and dot products) that ``rotate_about`` turns by ``angle``."""
    v = rotate_about(np.array([[1.0, 0.0]]), np.zeros(2), angle)[0]
    return math.atan2(v[1], v[0])


def _turned(rest: np.ndarray, pose: np.ndarray, a: int, b: int) -> float:
    """How far the bone ``a → b`` has turned from rest (signed, radians)."""
    d, r = pose[b] - pose[a], rest[b] - rest[a]
    return math.atan2(r[0] * d[1] - r[1] * d[0], float(r @ d))


def _elevation(pose: np.ndarray, frame: BodyFrame, arm: BodyPart) -> float:
    out = 1.0 if arm.tip == 10 else -1.0
    return bone_elevation(pose, frame, pose[1], pose[arm.chain[0]], out)


def _across(pose: np.ndarray, knee: int, ankle: int) -> float:
    """The knee's signed distance from the hip → ankle line (px)."""
    axis = (pose[ankle] - pose[2]) / np.linalg.norm(pose[ankle] - pose[2])
    d = pose[knee] - pose[2]
    return float(axis[0] * d[1] - axis[1] * d[0])


@pytest.mark.parametrize(("cycles", "amp", "steps", "knee"),
                         [(1.0, 1.0, 1, 0.0), (2.0, 0.5, 2, 0.0), (0.2, 1.0, 1, 0.0), (1.0, 1.0, 1, 4.0)])
def test_front_walk_lifts_each_leg_in_turn_20_percent_dips_3_percent_and_swings_the_arms_8_degrees(
        cycles: float, amp: float, steps: int, knee: float) -> None:
    """The leg's length is the sum of its bones; a lifted leg foreshortens (the knee keeps its
    offset across the hip → foot line); a third arm swings with the first."""
    kp, edges = _figure(knee=knee)
    body = _body(kp)
    frame = body_frame(body, kp)
    arms = [*ARMS, BodyPart("head", None, (0,), (1,))]
    beats = walk_beats(kp, body, edges, frame, LEGS, arms, cycles, amp)
    assert [d for _, d in beats] == [0.0] + [2.0, 1.5, 1.5, 1.5] * steps
    np.testing.assert_array_equal(beats[0][0], kp)
    np.testing.assert_array_equal(beats[-1][0], kp)
    leg_length = float(np.linalg.norm(kp[3] - kp[2]) + np.linalg.norm(kp[4] - kp[3]))  # pelvis → knee → ankle
    for k, (pose, _) in enumerate(beats[1:-1]):
        if k % 2 == 1:  # contact: the body dips 3 % of its height (80 px), both feet stay planted
            np.testing.assert_allclose(pose[BODY_KEYS], kp[BODY_KEYS] + [0.0, 0.03 * 80.0 * amp], atol=1e-9)
            np.testing.assert_allclose(pose[[4, 6]], kp[[4, 6]], atol=1e-12)
            continue
        sign = 1.0 if k % 4 == 0 else -1.0
        lifted, planted = ((3, 4), (5, 6)) if sign > 0 else ((5, 6), (3, 4))
        np.testing.assert_array_equal(pose[list(planted)], kp[list(planted)])
        np.testing.assert_array_equal(pose[[1, 2]], kp[[1, 2]])
        # the lifted foot rises 20 % of the leg; the knee keeps its offset across the hip → foot line
        np.testing.assert_allclose(pose[lifted[1]], kp[lifted[1]] + [0.0, -0.2 * leg_length * amp], atol=1e-9)
        assert _across(pose, *lifted) == pytest.approx(_across(kp, *lifted), abs=1e-9)
        for j, arm in enumerate(arms):  # the arms turn at the shoulder against the legs, rigidly
            s = (1.0 if j % 2 == 0 else -1.0) * sign
            for a, b in zip((1, *arm.chain), arm.chain):
                assert _turned(kp, pose, a, b) == pytest.approx(_clockwise(s * math.radians(8.0) * amp), abs=1e-9)


@pytest.mark.parametrize("facing", ["right", "left"])
@pytest.mark.parametrize("amp", [1.0, 0.5])
def test_side_walk_swings_the_thighs_20_degrees_knee_bent_the_other_leg_trailing(facing: str, amp: float) -> None:
    """The lifted thigh swings 20° forwards and its shin 1.2 × that back about the knee; the
    other thigh trails 0.6 × 20° behind; facing left mirrors it."""
    kp, edges = _figure()
    body = _body(kp, "side", facing)
    beats = walk_beats(kp, body, edges, body_frame(body, kp), LEGS, ARMS, 1.0, amp)
    fwd = 1.0 if facing == "right" else -1.0
    swing = math.radians(20.0) * amp
    for pose, sign, lifted, other in ((beats[1][0], 1.0, LEGS[0], LEGS[1]), (beats[3][0], -1.0, LEGS[1], LEGS[0])):
        thigh = _turned(kp, pose, 2, lifted.chain[0])
        assert thigh == pytest.approx(_clockwise(-fwd * sign * swing), abs=1e-9)
        shin = _turned(kp, pose, lifted.chain[0], lifted.chain[1])
        assert shin == pytest.approx(_clockwise(-fwd * sign * swing + fwd * sign * 1.2 * swing), abs=1e-9)
        for a, b in ((2, other.chain[0]), (other.chain[0], other.chain[1])):
            assert _turned(kp, pose, a, b) == pytest.approx(_clockwise(fwd * sign * 0.6 * swing), abs=1e-9)
        np.testing.assert_array_equal(pose[[0, 1, 2]], kp[[0, 1, 2]])


@pytest.mark.parametrize(("arm_elevation", "amp"), [(-30.0, 1.0), (-30.0, 0.5), (-70.0, 1.0), (40.0, 1.0)])
@pytest.mark.parametrize("cycles", [1.0, 2.0])
def test_jump_crouches_9_rises_18_squashes_7_percent_on_planted_feet_arms_back_15_up_40_and_15(
        arm_elevation: float, amp: float, cycles: float) -> None:
    """Arms turn from their rest elevation, not past −80° (crouch), 60° (flight), 40° (landing)."""
    kp, edges = _figure(arm_elevation)
    body = _body(kp)
    frame = body_frame(body, kp)
    beats = jump_beats(kp, body, edges, frame, LEGS, ARMS, cycles, amp)
    n = round(cycles)
    assert [d for _, d in beats] == [0.0] + [3.0, 2.5, 2.0, 1.0, 2.0] * n
    for k in (0, 3, 5):
        np.testing.assert_array_equal(beats[k][0], kp)
    crouched, flight, landed = beats[1][0], beats[2][0], beats[4][0]
    now = math.radians(arm_elevation)
    for pose, drop, arms in ((crouched, 0.09, max(now - math.radians(15.0) * amp, math.radians(-80.0))),
                             (landed, 0.07, min(now + math.radians(15.0) * amp, math.radians(40.0)))):
        np.testing.assert_allclose(pose[[0, 1, 2]], kp[[0, 1, 2]] + [0.0, drop * 80.0 * amp], atol=1e-12)
        np.testing.assert_allclose(pose[[4, 6]], kp[[4, 6]], atol=1e-9)  # planted
        for leg in LEGS:  # seen from the front the straight legs foreshorten: knees on the hip → ankle line
            np.testing.assert_allclose(pose[leg.chain[0]], (pose[2] + pose[leg.chain[1]]) / 2, atol=1e-9)
        for arm in ARMS:
            assert _elevation(pose, frame, arm) == pytest.approx(arms, abs=1e-9)
            assert _turned(kp, pose, *arm.chain) == pytest.approx(_turned(kp, pose, 1, arm.chain[0]), abs=1e-9)
    lift = np.array([0.0, -0.18 * 80.0 * amp])
    np.testing.assert_allclose(flight[[0, 1, 2]], kp[[0, 1, 2]] + lift, atol=1e-12)
    reach = math.hypot(6.0, 40.0)  # pelvis → ankle
    np.testing.assert_allclose(flight[[4, 6]], kp[[4, 6]] + lift + [0.0, -0.15 * reach * amp], atol=1e-9)  # tucked
    for leg in LEGS:
        np.testing.assert_allclose(flight[leg.chain[0]], (flight[2] + flight[leg.chain[1]]) / 2, atol=1e-9)
    for arm in ARMS:
        assert _elevation(flight, frame, arm) == pytest.approx(min(now + math.radians(40.0) * amp,
                                                                   math.radians(60.0)), abs=1e-9)


@pytest.mark.parametrize(("cycles", "amp", "rocks"), [(1.0, 1.0, 1), (3.0, 0.5, 3), (0.1, 1.0, 1)])
@pytest.mark.parametrize("legs", [True, False])
def test_sway_rocks_7_degrees_about_the_feet_arms_lagging_a_third(cycles: float, amp: float, rocks: int,
                                                                   legs: bool) -> None:
    """About the feet's midpoint (without legs, the lowest point); planted feet stay where they
    can be reached."""
    kp, edges = _figure()
    body = _body(kp, legs=legs)
    beats = sway_beats(kp, body, edges, body_frame(body, kp), LEGS if legs else [], ARMS, cycles, amp)
    assert [d for _, d in beats] == [0.0] + [1.0, 2.0] * rocks + [1.0]
    np.testing.assert_array_equal(beats[0][0], kp)
    np.testing.assert_array_equal(beats[-1][0], kp)
    pivot = kp[[4, 6]].mean(axis=0) if legs else kp[4]  # the lowest keypoint (the first of the ankles)
    for k, (pose, _) in enumerate(beats[1:-1]):
        a = math.radians(7.0 if k % 2 == 0 else -7.0) * amp
        np.testing.assert_allclose(pose[[0, 1, 2]], rotate_about(kp[[0, 1, 2]], pivot, a), atol=1e-9)
        for arm in ARMS:
            for i, j in ((1, arm.chain[0]), arm.chain):
                assert _turned(kp, pose, i, j) == pytest.approx(_clockwise(a - a / 3.0), abs=1e-9)
        if not legs:
            np.testing.assert_allclose(pose[3:7], rotate_about(kp[3:7], pivot, a), atol=1e-9)
            continue
        for leg in LEGS:
            knee, ankle = leg.chain
            hip_to_foot = float(np.linalg.norm(kp[ankle] - pose[2]))
            if hip_to_foot <= float(np.linalg.norm(kp[ankle] - PELVIS)):
                np.testing.assert_allclose(pose[ankle], kp[ankle], atol=1e-9)
            else:  # out of reach: on the hip → foot line, the rest reach from the hip
                d = (pose[ankle] - pose[2]) / np.linalg.norm(pose[ankle] - pose[2])
                np.testing.assert_allclose(d, (kp[ankle] - pose[2]) / hip_to_foot, atol=1e-9)
                assert np.linalg.norm(pose[ankle] - pose[2]) == pytest.approx(np.linalg.norm(kp[ankle] - PELVIS))


def test_a_knee_bent_at_rest_keeps_bending_that_way_else_outwards_or_forwards() -> None:
    """The jump's crouch on planted feet (the side view's two-bone inverse kinematics); a knee
    off the hip → ankle line by 1 px (2.5 % of the leg, under the 5 % that counts) is straight."""
    for knee, facing, right_out in ((3.0, "right", 1.0), (-3.0, "right", -1.0), (0.0, "right", 1.0),
                                    (0.0, "left", -1.0), (1.0, "right", 1.0), (-1.0, "left", -1.0)):
        kp, edges = _figure(knee=knee)
        body = _body(kp, "side", facing)
        crouched = jump_beats(kp, body, edges, body_frame(body, kp), LEGS, ARMS, 1.0, 1.0)[1][0]
        for leg, side in zip(LEGS, (-1.0, 1.0), strict=True):
            want = side * right_out if abs(knee) > 2.0 else right_out  # out at rest, else the facing
            assert (crouched[leg.chain[0], 0] - crouched[leg.chain[1], 0]) * want > 1.0, (knee, facing, leg.side)
            for a, b in ((leg.chain[0], leg.chain[1]), (2, leg.chain[0])):  # bone lengths kept
                assert np.linalg.norm(crouched[b] - crouched[a]) == pytest.approx(np.linalg.norm(kp[b] - kp[a]))


def test_crouched_knees_bend_to_their_rest_side_by_a_measurable_amount() -> None:
    kp, edges = _figure(knee=3.0)
    body = _body(kp, "side", "right")
    crouched = jump_beats(kp, body, edges, body_frame(body, kp), LEGS, ARMS, 1.0, 1.0)[1][0]
    for leg in LEGS:
        mid = (crouched[2] + crouched[leg.chain[1]]) / 2
        assert abs(crouched[leg.chain[0], 0] - mid[0]) > 5.0


def _legged(xs: list[float], heights: list[float]) -> tuple[np.ndarray, list[BodyPart]]:
    """A spine at y = 40 from x = 10 to 90 and one-keypoint legs at ``(x, y)``, each from the spine."""
    spine = [[x, 40.0] for x in np.linspace(10.0, 90.0, 5)]
    kp = np.array(spine + [[x, y] for x, y in zip(xs, heights, strict=True)])
    return kp, [BodyPart("leg", None, (5 + i,), (int(np.argmin(np.abs(np.linspace(10.0, 90.0, 5) - x))),))
                for i, x in enumerate(xs)]


@pytest.mark.parametrize(("view", "xs", "heights", "first", "second"), [
    # four legs seen from the side: the outer back leg with the outer front leg (diagonals)
    ("side", [70.0, 20.0, 80.0, 30.0], [70.0] * 4, {20.0, 80.0}, {30.0, 70.0}),
    # six: every other leg along each side, a leg and its neighbour across in different sets
    ("side", [90.0, 10.0, 30.0, 70.0, 20.0, 80.0], [70.0] * 6, {10.0, 30.0, 80.0}, {20.0, 70.0, 90.0}),
    # three: one of them on its own
    ("side", [20.0, 80.0, 30.0], [70.0] * 3, {20.0}, {30.0, 80.0}),
    # four from the front, ordered up the body: the lower left with the upper right
    ("front", [25.0, 80.0, 20.0, 75.0], [60.0, 70.0, 70.0, 60.0], {20.0, 75.0}, {25.0, 80.0}),
])
def test_leg_sets_alternate_along_each_side(view: str, xs: list[float], heights: list[float], first: set[float],
                                            second: set[float]) -> None:
    kp, legs = _legged(xs, heights)
    body = Body(parts=tuple(legs), names=(None,) * len(kp), view=view, orientation="upright", up=(0.0, -1.0),
                facing="right" if view == "side" else None)
    a, b = leg_sets(kp, legs, body_frame(body, kp), body)
    assert {xs[i] for i in a} == first and {xs[i] for i in b} == second
    assert sorted(a + b) == list(range(len(xs)))
    for i in range(2):  # one or two legs: left/right
        kp2, two = _legged(xs[: i + 1], heights[: i + 1])
        assert leg_sets(kp2, two, body_frame(body, kp2), body) == ([0], [1] if i else [])


@pytest.mark.parametrize("view", ["side", "front"])
def test_one_keypoint_legs_step_jump_and_sway_on_their_tips(view: str) -> None:
    """Legs that are only a foot (one keypoint hanging from the pelvis): planted feet stay put,
    a front step lifts the foot 20 % of the leg, a side step swings it 20° forwards."""
    kp, edges = _figure()
    kp, edges = kp[[0, 1, 2, 4, 6, 7, 8, 9, 10]], np.array([[0, 1], [1, 2], [2, 3], [2, 4], [1, 5], [5, 6],
                                                           [1, 7], [7, 8]])
    legs = [BodyPart("leg", "right", (3,), (2,)), BodyPart("leg", "left", (4,), (2,))]
    arms = [BodyPart("arm", "right", (5, 6), (1,)), BodyPart("arm", "left", (7, 8), (1,))]
    body = Body(parts=(BodyPart("head", None, (0,), (1,)), *arms, *legs), names=(None,) * len(kp), view=view,
                orientation="upright", up=(0.0, -1.0), facing="right" if view == "side" else None)
    frame = body_frame(body, kp)
    walk = walk_beats(kp, body, edges, frame, legs, arms, 1.0, 1.0)
    length = float(np.linalg.norm(kp[3] - kp[2]))
    if view == "front":
        np.testing.assert_allclose(walk[1][0][3], kp[3] + [0.0, -0.2 * length], atol=1e-9)
    else:
        assert _turned(kp, walk[1][0], 2, 3) == pytest.approx(_clockwise(-math.radians(20.0)), abs=1e-9)
    np.testing.assert_allclose(walk[2][0][[3, 4]], kp[[3, 4]], atol=1e-9)  # contact
    jump = jump_beats(kp, body, edges, frame, legs, arms, 1.0, 1.0)
    for k in (1, 4):  # crouched, landed
        np.testing.assert_allclose(jump[k][0][[3, 4]], kp[[3, 4]], atol=1e-9)
        assert jump[k][0][2, 1] > kp[2, 1] + 5.0
    sway = sway_beats(kp, body, edges, frame, legs, arms, 1.0, 1.0)
    np.testing.assert_allclose(sway[1][0][[3, 4]], kp[[3, 4]], atol=1e-9)
