"""posing: the body frame, what hangs from a joint, rigid turns against a rotation matrix, elevations,
and the two ways of placing a leg (two-bone IK and the foreshortened front view) against their formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexiclip.motion.presets.posing import (BodyFrame, body_frame, bone_elevation, downstream, place_leg, turn,
                                             turn_to)
from flexiclip.rig.body import Body, BodyPart

PATH5 = np.array([[0, 1], [1, 2], [2, 3], [3, 4]])
UPRIGHT = BodyFrame(np.array([0.0, -1.0]), np.array([1.0, 0.0]), 100.0)


def _body(parts: list[BodyPart], num_keypoints: int, up: tuple[float, float] = (0.0, -1.0)) -> Body:
    return Body(parts=tuple(parts), names=(None,) * num_keypoints, view="front", orientation="upright", up=up)


def _rotated(points: np.ndarray, centre: np.ndarray, angle: float) -> np.ndarray:
    """Screen axes (y down): a positive angle turns +x towards +y."""
    c, s = math.cos(angle), math.sin(angle)
    return (np.asarray(points, dtype=np.float64) - centre) @ np.array([[c, s], [-s, c]]) + centre


def test_body_frame_normalises_up_and_puts_right_90_degrees_clockwise() -> None:
    rest = np.array([[0.0, 0.0], [30.0, 40.0], [-6.0, 8.0]])
    frame = body_frame(_body([], 3, up=(3.0, 4.0)), rest)
    np.testing.assert_allclose(frame.up, [0.6, 0.8], atol=1e-15)
    np.testing.assert_allclose(frame.right, [-0.8, 0.6], atol=1e-15)
    assert frame.up.dtype == frame.right.dtype == np.float64
    assert frame.height == pytest.approx(50.0, abs=1e-12)  # along up: 0, 50, 2.8
    upright = body_frame(_body([], 3), rest)
    np.testing.assert_array_equal(upright.right, [1.0, 0.0])  # (0, -1) → (1, 0): the viewer's right
    assert upright.height == pytest.approx(40.0, abs=1e-12)  # y from 0 to 40 is 40 px along -y


def test_body_frame_height_is_at_least_one_px_and_a_zero_up_stays_zero() -> None:
    flat = np.array([[10.0, 5.0], [40.0, 5.0], [20.0, 5.4]])
    assert body_frame(_body([], 3), flat).height == 1.0  # 0.4 px tall
    assert body_frame(_body([], 3), flat * [1.0, 0.0] + [0.0, 5.0]).height == 1.0  # 0 px tall
    assert body_frame(_body([], 3), np.array([[0.0, 0.0], [0.0, 1.5]])).height == 1.5
    zero = body_frame(_body([], 3, up=(0.0, 0.0)), flat)
    assert np.isfinite(zero.up).all() and not zero.up.any() and zero.height == 1.0


def test_downstream_is_the_branch_past_the_joint_sorted() -> None:
    assert downstream(PATH5, 5, 2, 3) == [3, 4]
    assert downstream(PATH5, 5, 1, 0) == [0]
    assert downstream(PATH5, 5, 2, 1) == [0, 1]
    assert downstream(PATH5[::-1], 5, 0, 1) == [1]  # 4 of 5 keypoints: the body, not a branch
    star = np.array([[0, 1], [0, 2], [2, 3], [0, 4], [4, 5], [5, 6]])
    assert downstream(star, 7, 0, 4) == [4, 5, 6]  # 3 of 7
    assert downstream(star, 7, (0, 5), 4) == [4]  # a tuple of joints all stop the walk
    assert downstream(star, 6 + 1, (0,), 2) == [2, 3]


def test_downstream_keeps_exactly_half_and_gives_the_body_back_as_first_only() -> None:
    path4 = np.array([[0, 1], [1, 2], [2, 3]])
    assert downstream(path4, 4, 1, 2) == [2, 3]  # 2 of 4: still a branch
    ring = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    assert downstream(ring, 4, 0, 1) == [1]  # the graph joins up past the joint
    assert downstream(ring, 4, (0, 2), 1) == [1]
    assert downstream(ring, 4, (0, 2), 3) == [3]
    loop = np.array([[0, 1], [1, 2], [2, 0], [0, 3], [3, 4], [4, 5], [5, 3]])
    assert downstream(loop, 6, 0, 3) == [3, 4, 5]  # 3 of 6, a loop of its own


def _arm_rig() -> tuple[np.ndarray, np.ndarray, BodyPart]:
    # hips 0, shoulder 1, elbow 2, hand 3, fingers 4 (hanging from the hand), head 5
    kp = np.array([[50.0, 80.0], [50.0, 40.0], [70.0, 40.0], [90.0, 40.0], [100.0, 45.0], [50.0, 20.0]])
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [1, 5]])
    return kp, edges, BodyPart("arm", "right", (2, 3, 4), (1,))


@pytest.mark.parametrize("angle", [0.3, -1.1, math.pi, 2.5])
def test_turn_rotates_what_hangs_from_the_joint_by_the_screen_angle(angle: float) -> None:
    kp, edges, arm = _arm_rig()
    body = _body([arm], 6)
    out = turn(kp, body, edges, arm, angle)
    np.testing.assert_allclose(out[[2, 3, 4]], _rotated(kp[[2, 3, 4]], kp[1], angle), atol=1e-12)
    np.testing.assert_array_equal(out[[0, 1, 5]], kp[[0, 1, 5]])
    at_elbow = turn(kp, body, edges, arm, angle, start=1)
    np.testing.assert_allclose(at_elbow[[3, 4]], _rotated(kp[[3, 4]], kp[2], angle), atol=1e-12)
    np.testing.assert_array_equal(at_elbow[[0, 1, 2, 5]], kp[[0, 1, 2, 5]])
    at_hand = turn(kp, body, edges, arm, angle, start=2)
    np.testing.assert_allclose(at_hand[4], _rotated(kp[[4]], kp[3], angle)[0], atol=1e-12)
    np.testing.assert_array_equal(at_hand[:4], kp[:4])


def test_turn_about_a_base_of_several_keypoints_turns_about_their_mean() -> None:
    kp = np.array([[40.0, 50.0], [60.0, 50.0], [50.0, 70.0], [50.0, 90.0], [50.0, 30.0]])
    edges = np.array([[0, 1], [0, 2], [1, 2], [2, 3], [0, 4], [1, 4]])
    tail = BodyPart("tail", None, (2, 3), (0, 1))
    out = turn(kp, _body([tail], 5), edges, tail, 0.5)
    np.testing.assert_allclose(out[[2, 3]], _rotated(kp[[2, 3]], np.array([50.0, 50.0]), 0.5), atol=1e-12)
    np.testing.assert_array_equal(out[[0, 1, 4]], kp[[0, 1, 4]])


def test_turn_returns_a_new_float64_pose_when_nothing_turns() -> None:
    kp, edges, arm = _arm_rig()
    body = _body([arm], 6)
    ints = kp.astype(np.int64)
    root = BodyPart("torso", None, (1, 5), ())
    for out in (turn(ints, body, edges, arm, 0.0), turn(ints, body, edges, arm, 1.0, start=3),
                turn(ints, body, edges, arm, 1.0, start=7), turn(ints, body, edges, root, 1.0)):
        assert out.dtype == np.float64 and out is not ints
        np.testing.assert_array_equal(out, kp)
    moved = turn(ints, body, edges, arm, 1.0, start=2)
    assert moved.dtype == np.float64
    np.testing.assert_allclose(moved[4], _rotated(kp[[4]], kp[3], 1.0)[0], atol=1e-12)  # not rounded to int
    assert not np.array_equal(moved[4], np.round(moved[4]))
    before = kp.copy()
    turn(kp, body, edges, arm, 1.0)
    np.testing.assert_array_equal(kp, before)  # the input pose is not changed


@pytest.mark.parametrize(("b", "outward", "want"), [
    ((10.0, 0.0), 1.0, 0.0), ((0.0, -10.0), 1.0, math.pi / 2), ((0.0, 10.0), 1.0, -math.pi / 2),
    ((-10.0, 0.0), -1.0, 0.0), ((10.0, 0.0), -1.0, math.pi), ((3.0, -3.0), 1.0, math.pi / 4),
    ((-3.0, -3.0), -1.0, math.pi / 4), ((-3.0, 3.0), 1.0, -3 * math.pi / 4),
])
def test_bone_elevation_is_above_the_horizontal_on_the_outward_side(b: tuple[float, float], outward: float,
                                                                    want: float) -> None:
    a = np.array([5.0, 5.0])
    assert bone_elevation(np.zeros((1, 2)), UPRIGHT, a, a + b, outward) == pytest.approx(want, abs=1e-12)


def test_bone_elevation_uses_the_frames_axes() -> None:
    lying = BodyFrame(np.array([1.0, 0.0]), np.array([0.0, 1.0]), 10.0)  # up = +x, right = +y
    a = np.array([0, 0])
    assert bone_elevation(np.zeros((1, 2)), lying, a, np.array([4, 0]), 1.0) == pytest.approx(math.pi / 2)
    assert bone_elevation(np.zeros((1, 2)), lying, a, np.array([0, 4]), 1.0) == pytest.approx(0.0)
    assert bone_elevation(np.zeros((1, 2)), lying, a, np.array([0, 4]), -1.0) == pytest.approx(math.pi)


@pytest.mark.parametrize("elevation_deg", [80.0, -60.0, 170.0, -170.0, 0.0, 45.0])
@pytest.mark.parametrize("outward", [1.0, -1.0])
def test_turn_to_points_the_bone_at_the_elevation_the_short_way_round(elevation_deg: float, outward: float) -> None:
    kp, edges, arm = _arm_rig()
    kp = kp.copy()
    kp[[2, 3, 4]] = _rotated(kp[[2, 3, 4]], kp[1], -0.4)  # upper arm 0.4 rad above the horizontal
    body = _body([arm], 6)
    elevation = math.radians(elevation_deg)
    for start, pivot in ((0, 1), (1, 2)):
        out = turn_to(kp, body, edges, UPRIGHT, arm, start, elevation, outward)
        got = bone_elevation(out, UPRIGHT, out[pivot], out[arm.chain[start]], outward)
        assert math.remainder(got - elevation, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        now = bone_elevation(kp, UPRIGHT, kp[pivot], kp[arm.chain[start]], outward)
        delta = math.remainder(elevation - now, 2 * math.pi)
        assert abs(delta) <= math.pi
        # elevation grows towards up: anticlockwise on screen on the right side
        moved = list(arm.chain[start:])
        np.testing.assert_allclose(out[moved], _rotated(kp[moved], kp[pivot], -delta * outward), atol=1e-9)


def test_turn_to_leaves_a_pose_it_cannot_turn() -> None:
    kp, edges, arm = _arm_rig()
    body = _body([arm], 6)
    ints = kp.astype(np.int64)
    for pose in (kp, ints):
        for out in (turn_to(pose, body, edges, UPRIGHT, arm, 3, 1.0, 1.0),
                    turn_to(pose, body, edges, UPRIGHT, BodyPart("torso", None, (1, 5), ()), 0, 1.0, 1.0)):
            assert out is not pose and out.dtype == np.float64
            np.testing.assert_array_equal(out, kp)


def test_bone_elevation_of_float32_points_is_computed_in_float64() -> None:
    a, b = np.float32([1e-3, 2e-3]), np.float32([1000.1, -3000.7])
    want = math.atan2(-(float(b[1]) - float(a[1])), float(b[0]) - float(a[0]))
    assert bone_elevation(np.zeros((1, 2)), UPRIGHT, a, b, 1.0) == want


# a leg: hip base 0, knee 1, ankle 2, toe 3 (thigh 30 px, shin 40 px)
LEG_REST = np.array([[50.0, 50.0], [50.0, 80.0], [50.0, 120.0], [60.0, 122.0], [50.0, 10.0]])
LEG = BodyPart("leg", "left", (1, 2, 3), (0,))


def test_a_one_keypoint_leg_moves_only_its_tip() -> None:
    rest = LEG_REST[:3]
    foot = BodyPart("leg", None, (2,), (1,))
    out = place_leg(rest, rest, foot, rest[1], np.array([70.0, 110.0]), np.array([1.0, 0.0]))
    np.testing.assert_array_equal(out, [rest[0], rest[1], [70.0, 110.0]])
    assert out.dtype == np.float64


@pytest.mark.parametrize("foot", [(70.0, 100.0), (20.0, 95.0), (50.0, 85.0), (80.0, 60.0)])
@pytest.mark.parametrize("bend", [(1.0, 0.0), (-1.0, 0.0)])
def test_side_view_ik_plants_the_ankle_keeps_the_bones_and_bends_the_knee_as_asked(
        foot: tuple[float, float], bend: tuple[float, float]) -> None:
    hip, target, towards = np.array([52.0, 48.0]), np.array(foot), np.array(bend)
    out = place_leg(LEG_REST, LEG_REST, LEG, hip, target, towards)
    np.testing.assert_allclose(out[2], target, atol=1e-9)
    assert np.linalg.norm(out[1] - hip) == pytest.approx(30.0, abs=1e-9)
    assert np.linalg.norm(out[2] - out[1]) == pytest.approx(40.0, abs=1e-9)
    axis = target - hip
    normal = np.array([-axis[1], axis[0]])
    side = float((out[1] - hip) @ normal) * float(normal @ towards)
    assert side > 0  # the knee is on the side of ``bend``
    np.testing.assert_allclose(out[3], LEG_REST[3] + (target - LEG_REST[2]), atol=1e-9)  # the toe follows
    np.testing.assert_array_equal(out[[0, 4]], LEG_REST[[0, 4]])


def test_out_of_reach_the_leg_stretches_straight_towards_the_foot() -> None:
    hip = np.array([50.0, 50.0])
    for foot in (np.array([50.0, 200.0]), np.array([50.0 + 42.0, 50.0 + 56.0]), np.array([50.0, 120.0])):
        out = place_leg(LEG_REST, LEG_REST, LEG, hip, foot, np.array([1.0, 0.0]))
        axis = (foot - hip) / np.linalg.norm(foot - hip)
        np.testing.assert_allclose(out[1], hip + 30.0 * axis, atol=1e-9)
        np.testing.assert_allclose(out[2], hip + 70.0 * axis, atol=1e-9)


@pytest.mark.parametrize("near", [5.0, 0.5, 1e-9])
def test_a_foot_too_near_the_hip_folds_the_leg_to_its_shortest_reach(near: float) -> None:
    hip = np.array([0.0, 0.0])  # at the origin, ``near`` is the foot's distance exactly
    rest = LEG_REST - [50.0, 50.0]
    out = place_leg(rest, rest, LEG, hip, np.array([0.0, near]), np.array([1.0, 0.0]))
    np.testing.assert_allclose(out[2], hip + [0.0, 10.0 + 1e-6], atol=1e-9)  # |l1 − l2| + 1e-6 along the line
    assert np.linalg.norm(out[1] - hip) == pytest.approx(30.0, abs=1e-6)
    assert np.linalg.norm(out[2] - out[1]) == pytest.approx(40.0, abs=1e-6)
    still = place_leg(rest, rest, LEG, hip, np.array([0.0, near * 0.99]) if near == 1e-9 else hip,
                      np.array([1.0, 0.0]))
    np.testing.assert_array_equal(still, rest)  # under 1e-9 px: the pose is left as it is


def test_at_full_reach_less_1e_9_px_the_leg_is_straight_and_just_inside_it_bends() -> None:
    rest = LEG_REST - [50.0, 50.0]  # the hip at the origin: the foot's distance is its y exactly
    hip = np.zeros(2)
    for y in (70.0 - 1e-9, 70.0 - 5e-10, 70.0):
        out = place_leg(rest, rest, LEG, hip, np.array([0.0, y]), np.array([1.0, 0.0]))
        np.testing.assert_array_equal(out[[1, 2]], [[0.0, 30.0], [0.0, 70.0]])  # straight, at l1 and l1 + l2
    out = place_leg(rest, rest, LEG, hip, np.array([0.0, 69.5]), np.array([1.0, 0.0]))
    np.testing.assert_allclose(out[2], [0.0, 69.5], atol=1e-12)
    assert out[1, 0] > 4.0  # the knee bends, to the side of ``bend`` (+x)


def test_a_bend_along_the_leg_puts_the_knee_on_the_lines_left_normal() -> None:
    rest = LEG_REST - [50.0, 50.0]
    hip, foot = np.zeros(2), np.array([0.0, 50.0])  # d = (0, 50): (-d_y, d_x) = (-50, 0)
    for bend in (np.array([0.0, 1.0]), np.array([0.0, -1.0])):
        out = place_leg(rest, rest, LEG, hip, foot, bend)
        assert out[1, 0] < -10.0
    assert place_leg(rest, rest, LEG, hip, foot, np.array([1.0, 0.0]))[1, 0] > 10.0


def test_a_leg_without_a_base_hangs_from_its_knee() -> None:
    rest = LEG_REST - [50.0, 50.0]
    rootless = BodyPart("leg", None, (1, 2, 3), ())
    hip, foot = np.zeros(2), np.array([30.0, 20.0])
    out = place_leg(rest, rest, rootless, hip, foot, np.array([1.0, 0.0]))
    assert np.isfinite(out).all()
    np.testing.assert_allclose(out[1], hip, atol=1e-5)  # a thigh of length 0: the knee on the hip
    assert np.linalg.norm(out[2] - out[1]) == pytest.approx(40.0, abs=1e-5)


def test_a_foot_on_the_hip_leaves_the_pose() -> None:
    pose = LEG_REST + 1.0
    out = place_leg(pose, LEG_REST, LEG, np.array([5.0, 5.0]), np.array([5.0, 5.0]), np.array([1.0, 0.0]))
    np.testing.assert_array_equal(out, pose)
    assert out is not pose


def test_bone_lengths_come_from_the_rest_pose_and_its_base_mean() -> None:
    pose = LEG_REST * 2.0  # a stretched pose: only the rest lengths count
    rest = LEG_REST.copy()
    rest[0] = [40.0, 80.0 - math.sqrt(30.0**2 - 10.0**2)]  # 30 px from the knee (50, 80), x and y apart
    two = BodyPart("leg", "left", (1, 2, 3), (0, 4))
    rest[4] = [60.0, rest[0, 1]]  # the base mean: (50, 80 − √800), 28.28 px above the knee
    hip, foot = np.array([0.0, 0.0]), np.array([30.0, 40.0])
    for leg, thigh in ((LEG, 30.0), (two, math.sqrt(800.0))):
        out = place_leg(pose, rest, leg, hip, foot, np.array([0.0, 1.0]))
        assert np.linalg.norm(out[1] - hip) == pytest.approx(thigh, abs=1e-9)
        np.testing.assert_allclose(out[2], foot, atol=1e-9)
    rest[4] = [60.0, 120.0 - rest[0, 1]]  # base mean (50, 60): a 20 px thigh, out of reach at 100 px: straight
    out = place_leg(pose, rest, two, hip, np.array([0.0, 100.0]), np.array([1.0, 0.0]))
    np.testing.assert_allclose(out[1], [0.0, 20.0], atol=1e-9)
    np.testing.assert_allclose(out[2], [0.0, 60.0], atol=1e-9)


def _foreshortened(rest: np.ndarray, hip: np.ndarray, foot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The docstring's front view: the rest leg turned onto hip → foot, shortened along it only."""
    base, knee, ankle = rest[0], rest[1], rest[2]
    rest_len = float(np.linalg.norm(ankle - base))
    u = (ankle - base) / rest_len
    n = np.array([-u[1], u[0]])
    axis = (foot - hip) / np.linalg.norm(foot - hip)
    normal = np.array([-axis[1], axis[0]])
    reach = min(float(np.linalg.norm(foot - hip)), rest_len)
    along, across = float((knee - base) @ u) * reach / rest_len, float((knee - base) @ n)
    return hip + along * axis + across * normal, hip + reach * axis


@pytest.mark.parametrize("foot", [(55.0, 100.0), (30.0, 110.0), (52.0, 130.0), (90.0, 60.0)])
def test_front_view_turns_the_rest_leg_onto_the_line_and_shortens_it(foot: tuple[float, float]) -> None:
    rest = LEG_REST.copy()
    rest[1] = [58.0, 82.0]  # a knee 8 px off the hip → ankle line
    hip, target = np.array([51.0, 52.0]), np.array(foot)
    out = place_leg(rest, rest, LEG, hip, target, np.array([1.0, 0.0]), foreshorten=True)
    knee, ankle = _foreshortened(rest, hip, target)
    np.testing.assert_allclose(out[1], knee, atol=1e-9)
    np.testing.assert_allclose(out[2], ankle, atol=1e-9)
    np.testing.assert_allclose(out[3], rest[3] + ankle - rest[2], atol=1e-9)
    if np.linalg.norm(target - hip) <= 70.0:
        np.testing.assert_allclose(out[2], target, atol=1e-9)


def test_front_view_of_a_leg_with_no_length_counts_it_1_px_long() -> None:
    rest = np.array([[50.0, 50.0], [50.0, 50.0], [50.0, 50.0], [50.0, 50.0], [0.0, 0.0]])
    out = place_leg(rest, rest, LEG, np.array([50.0, 50.0]), np.array([50.0, 60.0]), np.array([1.0, 0.0]),
                    foreshorten=True)
    assert np.isfinite(out).all()
    np.testing.assert_allclose(out[[1, 2, 3]], [[50.0, 50.0], [50.0, 51.0], [50.0, 51.0]], atol=1e-12)


def test_integer_poses_are_posed_in_float64_not_rounded() -> None:
    rest = LEG_REST.astype(np.int64)
    hip, foot = np.array([52.0, 48.0]), np.array([70.3, 100.1])
    want = place_leg(LEG_REST, LEG_REST, LEG, hip, foot, np.array([1.0, 0.0]))
    for foreshorten in (False, True):
        out = place_leg(rest, LEG_REST, LEG, hip, foot, np.array([1.0, 0.0]), foreshorten=foreshorten)
        assert out.dtype == np.float64
        if not foreshorten:
            np.testing.assert_allclose(out, want, atol=1e-12)
        np.testing.assert_allclose(out[2], foot, atol=1e-9)
