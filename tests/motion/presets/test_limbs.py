"""limbs: greet, swish, nod, flap and wave keep their documented angles, counts and durations."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from flexiclip.motion.presets.limbs import flap_beats, greet_beats, nod_beats, outward_of, swish_beats, wave_beats
from flexiclip.motion.presets.posing import body_frame, bone_elevation
from flexiclip.rig.body import Body, BodyPart
from flexiclip.rig.body_labels import body_from_labels
from flexiclip.rig.limb_chains import rotate_about

# a head on a neck, a torso, two legs and a three-joint tail from the hips
KEYPOINTS = np.array([[50.0, 20.0], [50.0, 40.0], [50.0, 60.0], [42.0, 80.0], [58.0, 80.0],
                      [60.0, 62.0], [70.0, 64.0], [80.0, 66.0]])
EDGES = np.array([[0, 1], [1, 2], [2, 3], [2, 4], [2, 5], [5, 6], [6, 7]])
HEAD = BodyPart("head", None, (0,), (1,))
TAIL = BodyPart("tail", None, (5, 6, 7), (2,))
PARTS = [HEAD, BodyPart("torso", None, (2, 1), (2,)), BodyPart("leg", "left", (4,), (2,)),
         BodyPart("leg", "right", (3,), (2,)), TAIL]


def _body() -> Body:
    return body_from_labels(KEYPOINTS, PARTS)


def _clockwise(angle: float) -> float:
    """The signed angle (atan2 of the cross and dot products) that ``rotate_about`` turns by ``angle``."""
    v = rotate_about(np.array([[1.0, 0.0]]), np.zeros(2), angle)[0]
    return math.atan2(v[1], v[0])


def _turned(pose: np.ndarray, a: int | np.ndarray, b: int) -> float:
    """How far the bone ``a → b`` (``a`` a keypoint or a point) has turned from rest (signed, radians)."""
    pa = pose[a] if isinstance(a, int) else a
    ra = KEYPOINTS[a] if isinstance(a, int) else a
    d, r = pose[b] - pa, KEYPOINTS[b] - ra
    return math.atan2(r[0] * d[1] - r[1] * d[0], float(r @ d))


@pytest.mark.parametrize(("cycles", "amp", "tilts"), [(1.0, 1.0, 4), (2.0, 1.0, 6), (0.2, 0.5, 4)])
def test_greet_tilts_the_head_14_degrees_either_way_2_plus_2_cycles_times(cycles: float, amp: float,
                                                                          tilts: int) -> None:
    body = _body()
    beats = greet_beats(KEYPOINTS, body, EDGES, body_frame(body, KEYPOINTS), HEAD, cycles, amp)
    assert len(beats) == tilts + 2
    assert beats[0][1] == 0.0 and beats[-1][1] == 1.5
    np.testing.assert_array_equal(beats[0][0], KEYPOINTS)
    np.testing.assert_array_equal(beats[-1][0], KEYPOINTS)
    assert [d for _, d in beats[1:-1]] == [1.5] + [2.0] * (tilts - 1)
    neck = KEYPOINTS[1]
    for k, (pose, _) in enumerate(beats[1:-1]):
        sign = 1.0 if k % 2 == 0 else -1.0
        assert _turned(pose, neck, 0) == pytest.approx(_clockwise(sign * math.radians(14.0) * amp), abs=1e-9)
        np.testing.assert_array_equal(pose[1:], KEYPOINTS[1:])  # only the head moves


@pytest.mark.parametrize(("cycles", "amp", "steps"), [(1.0, 1.0, 4), (2.0, 1.0, 8), (0.3, 2.0, 4)])
def test_swish_turns_joint_j_by_18_degrees_times_j_plus_1_over_j_a_quarter_beat_behind(cycles: float, amp: float,
                                                                                       steps: int) -> None:
    body = _body()
    beats = swish_beats(KEYPOINTS, body, EDGES, body_frame(body, KEYPOINTS), TAIL, cycles, amp)
    assert len(beats) == steps + 2
    assert [d for _, d in beats] == [0.0] + [1.0] * (steps + 1)
    np.testing.assert_array_equal(beats[0][0], KEYPOINTS)
    np.testing.assert_array_equal(beats[-1][0], KEYPOINTS)
    hip = KEYPOINTS[2]
    joints = len(TAIL.chain)
    for s, (pose, _) in enumerate(beats[1:-1], start=1):
        # bone j's turn from rest is the sum of the turns at joints 0..j
        bones = [_turned(pose, hip, 5), _turned(pose, 5, 6), _turned(pose, 6, 7)]
        at_joint = np.diff(np.concatenate([[0.0], bones]))
        for j in range(joints):
            expected = math.radians(18.0) * amp * (j + 1) / joints * math.sin(2 * math.pi * s / 4 - j * math.pi / 2)
            assert at_joint[j] == pytest.approx(_clockwise(expected), abs=1e-9), (s, j)
        np.testing.assert_array_equal(pose[:5], KEYPOINTS[:5])  # the body stays


@pytest.mark.parametrize("view", ["front", "side-right", "side-left"])
@pytest.mark.parametrize(("cycles", "amp", "nods"), [(1.0, 1.0, 2), (2.0, 1.0, 4), (0.4, 0.5, 2)])
def test_nod_pitches_the_head_forward_and_back_twice_a_cycle(view: str, cycles: float, amp: float,
                                                             nods: int) -> None:
    """Side view: 16° towards the facing and 6° back; front view: 12° with the head 10 % nearer the neck."""
    body = _body()
    if view != "front":
        body = dataclasses.replace(body, view="side", facing=view.split("-")[1])
    beats = nod_beats(KEYPOINTS, body, EDGES, body_frame(body, KEYPOINTS), HEAD, cycles, amp)
    assert len(beats) == 2 * nods + 2
    assert [d for _, d in beats] == [0.0] + [2.0, 1.5] * nods + [1.5]
    np.testing.assert_array_equal(beats[0][0], KEYPOINTS)
    np.testing.assert_array_equal(beats[-1][0], KEYPOINTS)
    forward = 1.0 if view in ("front", "side-right") else -1.0
    dip = math.radians(12.0 if view == "front" else 16.0) * amp
    shrink = 1.0 - 0.10 * amp if view == "front" else 1.0
    neck = KEYPOINTS[1]
    rest_length = float(np.linalg.norm(KEYPOINTS[0] - neck))
    for k in range(nods):
        down, up = beats[1 + 2 * k][0], beats[2 + 2 * k][0]
        assert _turned(down, neck, 0) == pytest.approx(_clockwise(forward * dip), abs=1e-9)
        assert _turned(up, neck, 0) == pytest.approx(_clockwise(-forward * math.radians(6.0) * amp), abs=1e-9)
        assert float(np.linalg.norm(down[0] - neck)) == pytest.approx(shrink * rest_length, rel=1e-12)
        assert float(np.linalg.norm(up[0] - neck)) == pytest.approx(rest_length, rel=1e-12)
        for pose in (down, up):
            np.testing.assert_array_equal(pose[1:], KEYPOINTS[1:])


_WRISTS = {"straight": [26.0, 44.0], "folded": [40.0, 54.0], "bent": [33.0, 31.1]}  # forearm at 9°, 90°, 75°


def _winged(right: str) -> tuple[np.ndarray, np.ndarray, tuple[BodyPart, BodyPart], Body]:
    """The figure with two two-bone arms from the neck, the right one's wrist as :data:`_WRISTS` names."""
    wrist = _WRISTS[right]
    kp = np.vstack([KEYPOINTS, [[38.0, 42.0], wrist, [62.0, 42.0], [74.0, 44.0]]])
    edges = np.vstack([EDGES, [[1, 8], [8, 9], [1, 10], [10, 11]]])
    pair = (BodyPart("arm", "right", (8, 9), (1,)), BodyPart("arm", "left", (10, 11), (1,)))
    return kp, edges, pair, body_from_labels(kp, PARTS + list(pair))


@pytest.mark.parametrize("right", ["straight", "folded", "bent"])
@pytest.mark.parametrize(("cycles", "amp", "beats_up"), [(1.0, 1.0, 2), (2.0, 1.0, 4), (0.3, 0.5, 2)])
def test_flap_beats_both_parts_in_mirror_35_up_20_down_the_straight_outer_half_lagging_10(
        right: str, cycles: float, amp: float, beats_up: int) -> None:
    """Held out straight means the halves within 60°: a forearm bent 75° or 90° does not lag."""
    kp, edges, pair, body = _winged(right)
    beats = flap_beats(kp, body, edges, body_frame(body, kp), pair, cycles, amp)
    assert [d for _, d in beats] == [0.0] + [1.0] * (2 * beats_up + 1)
    np.testing.assert_array_equal(beats[0][0], kp)
    np.testing.assert_array_equal(beats[-1][0], kp)

    def turned(pose: np.ndarray, a: int, b: int) -> float:
        d, r = pose[b] - pose[a], kp[b] - kp[a]
        return math.atan2(r[0] * d[1] - r[1] * d[0], float(r @ d))

    for k, (pose, _) in enumerate(beats[1:-1]):
        angle = math.radians(35.0 if k % 2 == 0 else -20.0) * amp
        for part in pair:
            out = 1.0 if kp[part.tip, 0] > kp[:, 0].mean() else -1.0  # reaching out on the viewer's right
            upper, fore = turned(pose, 1, part.chain[0]), turned(pose, part.chain[0], part.tip)
            assert upper == pytest.approx(_clockwise(-angle * out), abs=1e-9), (k, part.name)
            held_out = right == "straight" or part.side == "left"
            lag = math.copysign(math.radians(10.0) * amp, angle) if held_out else 0.0
            assert fore - upper == pytest.approx(_clockwise(lag * out), abs=1e-9), (k, part.name)
        np.testing.assert_array_equal(pose[:8], kp[:8])  # only the arms move


def _armed(head_tip: list[float], chain: tuple[int, ...] = (8, 9)) -> tuple[np.ndarray, np.ndarray, BodyPart, Body]:
    """The figure with its head tip at ``head_tip`` and one arm from the neck reaching out on the viewer's right."""
    kp = np.vstack([KEYPOINTS, [[62.0, 42.0], [74.0, 44.0]]])
    kp[0] = head_tip
    edges = np.vstack([EDGES, [[1, 8], [8, 9]]] if len(chain) == 2 else [EDGES, [[1, 9], [8, 9]]])
    arm = BodyPart("arm", "left", chain, (1,))
    return kp, edges, arm, body_from_labels(kp, PARTS + [arm])


@pytest.mark.parametrize(("cycles", "amp", "extremes"), [(1.0, 1.0, 4), (2.0, 0.5, 6), (0.2, 1.0, 4)])
def test_wave_raises_the_upper_arm_to_minus_15_the_forearm_to_70_and_swings_25_degrees(
        cycles: float, amp: float, extremes: int) -> None:
    """A small head out of the way: the highest raise; the forearm swings ±25° × amplitude about
    the elbow, the upper arm following through by a fifth, ``2 + 2 × cycles`` times."""
    kp, edges, arm, body = _armed([50.0, 38.0])
    frame = body_frame(body, kp)
    beats = wave_beats(kp, body, edges, frame, arm, cycles, amp)
    assert [d for _, d in beats] == [0.0, 3.0, 1.0] + [2.0] * (extremes - 1) + [3.0]
    np.testing.assert_array_equal(beats[0][0], kp)
    np.testing.assert_array_equal(beats[-1][0], kp)
    raised = beats[1][0]
    assert math.degrees(bone_elevation(raised, frame, raised[1], raised[8], 1.0)) == pytest.approx(-15.0)
    assert math.degrees(bone_elevation(raised, frame, raised[8], raised[9], 1.0)) == pytest.approx(70.0)
    swing = math.radians(25.0) * amp

    def turned(pose: np.ndarray, a: int, b: int) -> float:  # from the raised pose
        d, r = pose[b] - pose[a], raised[b] - raised[a]
        return math.atan2(r[0] * d[1] - r[1] * d[0], float(r @ d))

    for k, (pose, _) in enumerate(beats[2:-1]):
        sign = 1.0 if k % 2 == 0 else -1.0  # up first (anticlockwise on the viewer's right), then down
        assert turned(pose, 1, 8) == pytest.approx(_clockwise(-sign * 0.2 * swing), abs=1e-9), k
        assert turned(pose, 8, 9) == pytest.approx(_clockwise(-sign * 1.2 * swing), abs=1e-9), k
        np.testing.assert_array_equal(pose[:8], kp[:8])


def test_a_one_bone_arm_rises_to_70_degrees_and_swings_whole() -> None:
    kp, edges, arm, body = _armed([50.0, 38.0], chain=(9,))
    frame = body_frame(body, kp)
    beats = wave_beats(kp, body, edges, frame, arm, 1.0, 1.0)
    raised = beats[1][0]
    assert math.degrees(bone_elevation(raised, frame, raised[1], raised[9], 1.0)) == pytest.approx(70.0)
    for k, (pose, _) in enumerate(beats[2:-1]):
        want = 70.0 + (25.0 if k % 2 == 0 else -25.0)  # up first, then down
        assert math.degrees(bone_elevation(pose, frame, pose[1], pose[9], 1.0)) == pytest.approx(want), k


def test_wave_lowers_the_raise_until_the_hand_clears_the_head_by_a_tenth_of_its_length() -> None:
    """A head at the shoulder's height reach: the forearm stays below 70°, and every moving keypoint
    keeps 1.1 head lengths (neck to tip) from the head's tip at rest, raised and at both swings."""
    kp, edges, arm, body = _armed([50.0, 26.0])
    frame = body_frame(body, kp)
    beats = wave_beats(kp, body, edges, frame, arm, 1.0, 1.0)
    raised = beats[1][0]
    fore = math.degrees(bone_elevation(raised, frame, raised[8], raised[9], 1.0))
    assert fore < 69.0 and round(fore) % 10 == 0
    clear = 1.1 * float(np.linalg.norm(kp[0] - kp[1]))
    for pose in (raised, beats[2][0], beats[3][0]):
        assert float(np.linalg.norm(pose[[8, 9]] - pose[0], axis=1).min()) >= clear


@pytest.mark.parametrize("up", [(0.0, -1.0), (1.0, 0.0)])
def test_outward_of_is_the_side_of_the_tip_else_the_base_else_the_facing(up: tuple[float, float]) -> None:
    """Across the body axis through the keypoints' mean, on the viewer's right (+1) or left (−1) of
    an upright body; a body lying on its side (``up`` to the canvas right) turns it."""
    upright = up == (0.0, -1.0)

    def place(across: float, along: float) -> list[float]:  # canvas point at (across, along) from (50, 50)
        return [50.0 + across, 50.0 - along] if upright else [50.0 + along, 50.0 + across]

    cases = [(place(10.0, 0.0), place(-3.0, 0.0), None, 1.0), (place(-10.0, 0.0), place(3.0, 0.0), None, -1.0),
             (place(0.0, 20.0), place(4.0, 10.0), None, 1.0), (place(0.0, 20.0), place(-4.0, 10.0), None, -1.0),
             (place(0.0, 20.0), place(0.0, 10.0), "right", 1.0), (place(0.0, 20.0), place(0.0, 10.0), "left", -1.0),
             (place(0.0, 20.0), place(0.0, 10.0), None, 1.0),
             # half a pixel off the axis is off it: the tip decides, not the base or the facing
             (place(0.5, 20.0), place(-4.0, 10.0), "left", 1.0), (place(0.0, 20.0), place(0.5, 10.0), "left", 1.0)]
    for tip, base, facing, want in cases:
        # the mean at (50, 50): the tip's and the base's images through it, two points on the axis
        kp = np.array([tip, base, [100.0 - tip[0], 100.0 - tip[1]], [100.0 - base[0], 100.0 - base[1]],
                       place(0.0, -30.0), place(0.0, 30.0)])
        part = BodyPart("arm", None, (0,), (1,))
        body = Body(parts=(part,), names=(None,) * 6, view="side", orientation="upright", up=up, facing=facing)
        frame = body_frame(body, kp)
        assert outward_of(part, kp, frame, body) == want, (tip, base, facing, up)
