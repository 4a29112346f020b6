"""limbs: wave's ladder of raises, flap's straight test at its bounds, nod's dip of what the head carries,
and the side rule of ``outward_of`` at its 1e-6 px bound."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from flexiclip.motion.presets.limbs import flap_beats, nod_beats, outward_of, wave_beats
from flexiclip.motion.presets.posing import body_frame, bone_elevation, turn, turn_to
from flexiclip.rig.body import Body, BodyPart
from flexiclip.rig.body_labels import body_from_labels

from tests.motion.presets.test_limbs import EDGES, HEAD, KEYPOINTS, PARTS, _armed, _clockwise, _winged

LADDER = [(upper, fore) for fore in (70.0, 60.0, 50.0, 40.0, 30.0) for upper in (-15.0, -30.0, 0.0)]


def _candidate(kp: np.ndarray, body: Body, edges: np.ndarray, arm: BodyPart, upper: float, fore: float,
               ) -> list[np.ndarray]:
    """The raise (upper arm, forearm elevations in degrees) and both ends of its swing, by the docstring."""
    frame = body_frame(body, kp)
    out, swing = 1.0, math.radians(25.0)  # the test arms reach out on the viewer's right
    raised = turn_to(kp, body, edges, frame, arm, 0, math.radians(upper), out)
    raised = turn_to(raised, body, edges, frame, arm, 1, math.radians(fore), out)
    ends = [turn(turn(raised, body, edges, arm, -s * 0.2 * swing, 0), body, edges, arm, -s * swing, 1)
            for s in (1.0, -1.0)]
    return [raised, *ends]


def _documented_raise(kp: np.ndarray, body: Body, edges: np.ndarray, arm: BodyPart) -> tuple[float, float]:
    """The first rung of the ladder whose moving keypoints keep 1.1 head lengths from the head's tip."""
    clear = 1.1 * float(np.linalg.norm(kp[0] - kp[1]))
    for upper, fore in LADDER:
        poses = _candidate(kp, body, edges, arm, upper, fore)
        moved = [k for k in range(len(kp)) if any(not np.allclose(p[k], kp[k]) for p in poses)]
        if min(float(np.linalg.norm(p[moved] - p[0], axis=1).min()) for p in poses) >= clear:
            return upper, fore
    return -15.0, 30.0


def _raise_of(kp: np.ndarray, body: Body, edges: np.ndarray, arm: BodyPart) -> tuple[float, float]:
    frame = body_frame(body, kp)
    raised = wave_beats(kp, body, edges, frame, arm, 1.0, 1.0)[1][0]
    upper = math.degrees(bone_elevation(raised, frame, raised[1], raised[arm.chain[0]], 1.0))
    fore = math.degrees(bone_elevation(raised, frame, raised[arm.chain[0]], raised[arm.chain[1]], 1.0))
    return round(upper, 6), round(fore, 6)


# head tips that make each rung (and the fall-back) the first to clear; the test checks that they do
_HEADS = [(44.0, 30.0), (44.0, 24.0), (48.0, 26.0), (44.0, 18.0), (44.0, 16.0), (44.0, 20.0), (44.0, 10.0),
          (52.0, 32.0), (50.0, 6.0), (56.0, 22.0), (60.0, 30.0)]


def test_wave_takes_the_first_raise_of_the_ladder_that_keeps_clear_of_the_head() -> None:
    found = set()
    for head in _HEADS:
        kp, edges, arm, body = _armed(list(head))
        want = _documented_raise(kp, body, edges, arm)
        assert _raise_of(kp, body, edges, arm) == want, head
        found.add(want)
    # the heads reach every forearm rung, every upper-arm rung and the fall-back (no rung clears)
    assert {f for _, f in found} == {70.0, 60.0, 50.0, 40.0, 30.0} and {u for u, _ in found} == {-15.0, -30.0, 0.0}
    kp, edges, arm, body = _armed([50.0, 6.0])
    assert _raise_of(kp, body, edges, arm) == (-15.0, 30.0)
    poses = _candidate(kp, body, edges, arm, -15.0, 30.0)
    assert min(float(np.linalg.norm(p[[8, 9]] - p[0], axis=1).min()) for p in poses) < 1.1 * 34.0  # fall-back


def test_wave_without_a_head_or_its_base_takes_the_highest_raise() -> None:
    kp, edges, arm, body = _armed([50.0, 38.0])
    hand = _candidate(kp, body, edges, arm, -15.0, 70.0)[0][9]
    for parts in ([p for p in PARTS if p.name != "head"], [BodyPart("head", None, (0,), ())] + PARTS[1:]):
        tip = kp.copy()
        tip[0] = hand  # the head's tip where the raised hand goes: nothing to keep clear of all the same
        figure = body_from_labels(tip, parts + [arm])
        assert _raise_of(tip, figure, edges, arm) == (-15.0, 70.0)


def test_a_four_keypoint_arm_turns_its_forearm_at_the_middle_of_the_chain() -> None:
    kp = np.vstack([KEYPOINTS, [[58.0, 41.0], [64.0, 42.0], [70.0, 43.0], [76.0, 44.0]]])
    edges = np.vstack([EDGES, [[1, 8], [8, 9], [9, 10], [10, 11]]])
    kp[0] = [50.0, 38.0]
    arm = BodyPart("arm", "left", (8, 9, 10, 11), (1,))
    body = body_from_labels(kp, PARTS + [arm])
    frame = body_frame(body, kp)
    raised = wave_beats(kp, body, edges, frame, arm, 1.0, 1.0)[1][0]
    # the upper arm (neck → 8) at −15°; the outer half turns at chain position 2: 9 → 10 at 70°, 8 → 9 unturned
    assert math.degrees(bone_elevation(raised, frame, raised[1], raised[8], 1.0)) == pytest.approx(-15.0)
    assert math.degrees(bone_elevation(raised, frame, raised[9], raised[10], 1.0)) == pytest.approx(70.0)
    rest_bend = bone_elevation(kp, frame, kp[8], kp[9], 1.0) - bone_elevation(kp, frame, kp[1], kp[8], 1.0)
    now_bend = bone_elevation(raised, frame, raised[8], raised[9], 1.0) - math.radians(-15.0)
    assert now_bend == pytest.approx(rest_bend, abs=1e-9)


def _axial(facing: str) -> tuple[np.ndarray, np.ndarray, Body, BodyPart, BodyPart]:
    """A figure symmetric about x = 50 seen from the side, two arms from the neck along the axis (up)."""
    kp = np.array([[50.0, 20.0], [50.0, 40.0], [50.0, 60.0], [42.0, 80.0], [58.0, 80.0],
                   [50.0, 34.0], [50.0, 28.0], [50.0, 36.0], [50.0, 30.0]])
    edges = np.array([[0, 1], [1, 2], [2, 3], [2, 4], [1, 5], [5, 6], [1, 7], [7, 8]])
    arms = (BodyPart("arm", "left", (5, 6), (1,)), BodyPart("arm", "right", (7, 8), (1,)))
    parts = [HEAD, BodyPart("torso", None, (2, 1), (2,)), BodyPart("leg", "left", (4,), (2,)),
             BodyPart("leg", "right", (3,), (2,)), *arms]
    body = dataclasses.replace(body_from_labels(kp, parts), view="side", facing=facing)
    return kp, edges, body, arms[0], arms[1]


@pytest.mark.parametrize("facing", ["left", "right"])
def test_parts_on_the_body_axis_take_their_side_from_the_facing(facing: str) -> None:
    """Wave and flap of arms along the axis of a side view: they reach out towards the facing."""
    kp, edges, body, left, right = _axial(facing)
    frame = body_frame(body, kp)
    out = 1.0 if facing == "right" else -1.0
    assert outward_of(left, kp, frame, body) == out
    raised = wave_beats(kp, body, edges, frame, left, 1.0, 1.0)[1][0]
    assert math.degrees(bone_elevation(raised, frame, raised[1], raised[5], out)) == pytest.approx(-15.0)
    up = flap_beats(kp, body, edges, frame, (left, right), 1.0, 1.0)[1][0]
    for part in (left, right):
        d, r = up[part.chain[0]] - up[1], kp[part.chain[0]] - kp[1]
        turned = math.atan2(r[0] * d[1] - r[1] * d[0], float(r @ d))
        assert turned == pytest.approx(_clockwise(-math.radians(35.0) * out), abs=1e-9), part.side


def test_flap_lags_a_straight_wing_at_any_size_and_not_one_bent_exactly_60_degrees() -> None:
    kp, edges, pair, body = _winged("straight")
    centre = kp.mean(axis=0)

    def lag_of(points: np.ndarray) -> float:  # the right wing's forearm turn against its upper arm, first beat
        fig = body_from_labels(points, PARTS + list(pair))
        up = flap_beats(points, fig, edges, body_frame(fig, points), pair, 1.0, 1.0)[1][0]

        def turned(a: int, b: int) -> float:
            d, r = up[b] - up[a], points[b] - points[a]
            return math.atan2(r[0] * d[1] - r[1] * d[0], float(r @ d))
        return turned(8, 9) - turned(1, 8)

    full = lag_of(kp)
    assert abs(full) == pytest.approx(math.radians(10.0), abs=1e-9)
    tiny = centre + (kp - centre) * 0.02  # halves of 0.25 px
    assert lag_of(tiny) == pytest.approx(full, abs=1e-9)
    # the wrist turned about the elbow until the halves meet at 60° exactly in floats (cos = 0.5)
    base, mid = kp[1], kp[8]
    a = mid - base
    c, s = math.cos(math.radians(60.0)), math.sin(math.radians(60.0))
    near = mid + np.array([[c, -s], [s, c]]) @ a
    found = None
    for i in range(-60, 61):  # the wrist moved by a few ulps
        for j in range(-60, 61):
            wrist = near + np.array([i, j]) * np.spacing(near)
            b = wrist - mid
            if float(a @ b) / (float(np.linalg.norm(a)) * float(np.linalg.norm(b))) == 0.5:
                found = wrist
                break
        if found is not None:
            break
    assert found is not None
    bent = kp.copy()
    bent[9] = found
    assert lag_of(bent) == pytest.approx(0.0, abs=1e-12)


def test_a_front_nod_dips_what_the_head_carries() -> None:
    """Hair hanging from the head's tip, not in its chain, comes 10 % nearer the neck with the head."""
    kp = np.vstack([KEYPOINTS, [[44.0, 14.0]]])
    edges = np.vstack([EDGES, [[0, 8]]])
    body = body_from_labels(kp, PARTS)
    down = nod_beats(kp, body, edges, body_frame(body, kp), HEAD, 1.0, 1.0)[1][0]
    neck = kp[1]
    for k in (0, 8):
        assert float(np.linalg.norm(down[k] - neck)) == pytest.approx(0.9 * float(np.linalg.norm(kp[k] - neck)),
                                                                      rel=1e-12), k


def test_outward_of_counts_a_tip_or_base_exactly_1e_6_px_off_the_axis_as_off_it() -> None:
    def side(tip_x: float, base_x: float) -> float:
        kp = np.array([[tip_x, -20.0], [base_x, -10.0], [-tip_x, 20.0], [-base_x, 10.0], [0.0, 30.0], [0.0, -30.0]])
        assert float(kp.mean(axis=0)[0]) == 0.0
        part = BodyPart("arm", None, (0,), (1,))
        body = Body(parts=(part,), names=(None,) * 6, view="side", orientation="upright", up=(0.0, -1.0),
                    facing="left")
        return outward_of(part, kp, body_frame(body, kp), body)

    assert side(1e-6, -4.0) == 1.0  # the tip decides: 1e-6 px is off the axis
    assert side(0.0, 1e-6) == 1.0  # the base decides, not the facing
    assert side(0.0, 0.0) == -1.0  # both on it: the facing
