"""Motions of the whole figure on its legs: ``walk``, ``jump``, ``sway``.

The feet are planted by two-bone inverse kinematics (:func:`~.posing.place_leg`)
wherever the motion says they touch the ground; the body above them moves
rigidly. Beats as in :mod:`~flexiclip.motion.presets.limbs`. A leg without a base
(the rig's root labelled a leg) is neither stepped, turned nor planted, and an arm
without one is not turned: they move with the body.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from flexiclip.motion.presets.limbs import outward_of
from flexiclip.motion.presets.posing import BodyFrame, bone_elevation, downstream, place_leg, turn
from flexiclip.rig.body import Body, BodyPart
from flexiclip.rig.limb_chains import rotate_about

__all__ = ["walk_beats", "jump_beats", "sway_beats", "leg_sets"]

Pose = NDArray[np.float64]
Beats = list[tuple[Pose, float]]


def _leg_keys(edges: np.ndarray, num: int, legs: list[BodyPart]) -> set[int]:
    keys: set[int] = set()
    for leg in legs:
        joint = leg.base or (leg.chain[0],)
        keys.update(downstream(edges, num, joint, leg.chain[0]))
    return keys


def _bend(rest: Pose, leg: BodyPart, frame: BodyFrame, body: Body) -> np.ndarray:
    """Which way a knee bends: the side it already bends to at rest (off the hip → ankle
    line by more than 5 % of that line's length), else outwards in a front or back view
    and forwards in a side view."""
    if len(leg.chain) >= 2 and leg.base:
        hip, knee, ankle = rest[list(leg.base)].mean(axis=0), rest[leg.chain[0]], rest[leg.chain[1]]
        axis = ankle - hip
        n = np.array([-axis[1], axis[0]])
        off = float((knee - hip) @ n) / (float(np.linalg.norm(axis)) ** 2 or 1.0)
        if abs(off) > 0.05:
            return np.asarray(n * math.copysign(1.0, off), dtype=np.float64)
    if body.view == "side":
        return np.asarray(frame.right * (1.0 if body.facing != "left" else -1.0), dtype=np.float64)
    return np.asarray(frame.right * outward_of(leg, rest, frame, body), dtype=np.float64)


def _fold(body: Body) -> bool:
    """Whether knees bend towards the viewer (a front or back view): legs foreshorten."""
    return body.view != "side"


def _shift_body(rest: Pose, edges: np.ndarray, legs: list[BodyPart], moves: dict[int, Pose], lift: np.ndarray,
                planted: dict[int, np.ndarray], frame: BodyFrame, body: Body, tilt: float = 0.0,
                pivot: np.ndarray | None = None) -> Pose:
    """Everything but the legs moved by ``lift`` (and turned by ``tilt`` about ``pivot``);
    each leg in ``planted`` keeps its ankle there, the others swing with the body
    (their own pose taken from ``moves``). A leg's keypoints move with its hip: those
    :func:`~.posing.place_leg` does not place (a spur hanging from the knee) keep their
    offset from it."""
    num = len(rest)
    leg_keys = _leg_keys(edges, num, legs)
    pose = rest.copy()
    body_keys = [k for k in range(num) if k not in leg_keys]
    if tilt and pivot is not None:
        pose[body_keys] = rotate_about(rest[body_keys], pivot, tilt)
    pose[body_keys] = pose[body_keys] + lift
    for i, leg in enumerate(legs):
        own = moves.get(i, rest)
        keys = downstream(edges, num, leg.base or (leg.chain[0],), leg.chain[0])
        hip_rest = leg.pivot(rest)
        hip_now = leg.pivot(pose) if leg.base else None
        shift = (hip_now - hip_rest) if hip_now is not None and hip_rest is not None else lift
        pose[keys] = own[keys] + shift
        if i in planted and hip_now is not None:
            pose = place_leg(pose, rest, leg, hip_now, planted[i], _bend(rest, leg, frame, body), _fold(body))
    return np.asarray(pose, dtype=np.float64)


def leg_sets(rest: Pose, legs: list[BodyPart], frame: BodyFrame, body: Body) -> tuple[list[int], list[int]]:
    """Two alternating sets of legs: left/right for two legs; diagonal pairs for four
    (front-left with back-right); every other leg along each side for more."""
    if len(legs) <= 2:
        return [0], [1] if len(legs) > 1 else []
    along = frame.right if body.view == "side" else frame.up
    order = sorted(range(len(legs)), key=lambda i: float(rest[legs[i].chain[0]] @ along))
    sides: dict[float, list[int]] = {}
    for i in order:
        sides.setdefault(outward_of(legs[i], rest, frame, body), []).append(i)
    a: list[int] = []
    b: list[int] = []
    for s, (_, members) in enumerate(sorted(sides.items())):
        for j, i in enumerate(members):
            (a if (j + s) % 2 == 0 else b).append(i)
    return a, b


def walk_beats(rest: Pose, body: Body, edges: np.ndarray, frame: BodyFrame, legs: list[BodyPart],
               arms: list[BodyPart], cycles: float, amp: float) -> Beats:
    """Steps: a side view swings the two leg sets past each other (thighs ±20°, the
    swinging knee bent), a front view lifts them in turn (the foot rises 20 % of the
    leg); the body dips 3 % of its height at each contact and the arms swing against
    the legs by 8°."""
    set_a, set_b = leg_sets(rest, legs, frame, body)
    dip = -frame.up * 0.03 * frame.height * amp
    feet = {i: rest[leg.tip].copy() for i, leg in enumerate(legs)}
    side = body.view == "side"
    fwd = 1.0 if body.facing != "left" else -1.0
    swing, arm_swing = math.radians(20.0) * amp, math.radians(8.0) * amp

    def leg_length(leg: BodyPart) -> float:
        pts = [leg.pivot(rest), *(rest[k] for k in leg.chain)]
        return float(sum(np.linalg.norm(b - a) for a, b in zip(pts, pts[1:]) if a is not None))

    def step(lifted: list[int], sign: float) -> Pose:
        moves: dict[int, Pose] = {}
        for i in lifted:
            leg = legs[i]
            if side:  # the swinging leg passes forwards, knee bent
                p = turn(rest, body, edges, leg, -fwd * sign * swing, 0)
                moves[i] = turn(p, body, edges, leg, fwd * sign * 1.2 * swing, 1) if len(leg.chain) > 1 else p
            else:
                hip = leg.pivot(rest)
                foot = rest[leg.tip] + frame.up * 0.2 * leg_length(leg) * amp
                moves[i] = (place_leg(rest, rest, leg, hip, foot, _bend(rest, leg, frame, body), _fold(body))
                            if hip is not None else rest)
        if side:  # the other set trails behind
            for i in (set_b if lifted is set_a else set_a):
                moves[i] = turn(rest, body, edges, legs[i], fwd * sign * swing * 0.6, 0)
        pose = _shift_body(rest, edges, legs, moves, np.zeros(2), {}, frame, body)
        for k, arm in enumerate(arms):  # arms against the legs
            s = (1.0 if k % 2 == 0 else -1.0) * sign
            pose = turn(pose, body, edges, arm, s * arm_swing, 0)
        return pose

    def contact() -> Pose:
        planted = {i: feet[i] for i in range(len(legs))}
        return _shift_body(rest, edges, legs, {}, dip, planted, frame, body)

    beats: Beats = [(rest, 0.0)]
    for _ in range(max(1, round(cycles))):
        beats += [(step(set_a, 1.0), 2.0), (contact(), 1.5), (step(set_b, -1.0), 1.5), (contact(), 1.5)]
    beats[-1] = (rest, 1.5)
    return beats


def jump_beats(rest: Pose, body: Body, edges: np.ndarray, frame: BodyFrame, legs: list[BodyPart],
               arms: list[BodyPart], cycles: float, amp: float) -> Beats:
    """Anticipation, take-off, flight and landing: crouch 9 % of the height with the feet
    planted and the arms back 15°, rise 18 % with the legs tucked a little and the arms
    up 40°,
    land on the rest pose, squash 7 % on planted feet, recover."""
    feet = {i: rest[leg.tip].copy() for i, leg in enumerate(legs)}
    crouch = -frame.up * 0.09 * frame.height * amp
    squash = -frame.up * 0.07 * frame.height * amp
    lift = frame.up * 0.18 * frame.height * amp

    def with_arms(pose: Pose, turn_by: float, most: float) -> Pose:
        """Arms turned by ``turn_by`` (radians, up positive) from rest, not past ``most`` of elevation."""
        for arm in arms:
            out = outward_of(arm, rest, frame, body)
            pivot = arm.pivot(rest)
            now = bone_elevation(rest, frame, pivot, rest[arm.chain[0]], out) if pivot is not None else 0.0
            want = min(now + turn_by, most) if turn_by > 0 else max(now + turn_by, most)
            pose = turn(pose, body, edges, arm, -(want - now) * out, 0)
        return pose

    def tucked(leg: BodyPart) -> Pose:
        hip = leg.pivot(rest)
        if hip is None:
            return rest
        reach = float(np.linalg.norm(rest[leg.tip] - hip))
        return place_leg(rest, rest, leg, hip, rest[leg.tip] + frame.up * 0.15 * reach * amp,
                         _bend(rest, leg, frame, body), _fold(body))

    tuck = {i: tucked(leg) for i, leg in enumerate(legs)}
    crouched = with_arms(_shift_body(rest, edges, legs, {}, crouch, feet, frame, body),
                         -math.radians(15.0) * amp, -math.radians(80.0))
    flight = with_arms(_shift_body(rest, edges, legs, tuck, lift, {}, frame, body),
                       math.radians(40.0) * amp, math.radians(60.0))
    landed = with_arms(_shift_body(rest, edges, legs, {}, squash, feet, frame, body),
                       math.radians(15.0) * amp, math.radians(40.0))
    beats: Beats = [(rest, 0.0)]
    for _ in range(max(1, round(cycles))):
        beats += [(crouched, 3.0), (flight, 2.5), (rest, 2.0), (landed, 1.0), (rest, 2.0)]
    return beats


def sway_beats(rest: Pose, body: Body, edges: np.ndarray, frame: BodyFrame, legs: list[BodyPart],
               arms: list[BodyPart], cycles: float, amp: float) -> Beats:
    """The body rocks ±7° about the planted feet (the lowest point without legs); the
    legs follow by inverse kinematics and the arms lag the rock by a third."""
    angle = math.radians(7.0) * amp
    if legs:
        feet = {i: rest[leg.tip].copy() for i, leg in enumerate(legs)}
        pivot = np.mean([rest[leg.tip] for leg in legs], axis=0)
    else:
        feet = {}
        pivot = rest[int(np.argmin(rest @ frame.up))]

    def rock(a: float) -> Pose:
        if legs:
            pose = _shift_body(rest, edges, legs, {}, np.zeros(2), feet, frame, body, tilt=a, pivot=pivot)
        else:
            pose = rotate_about(rest, pivot, a)
        for arm in arms:
            pose = turn(pose, body, edges, arm, -a / 3.0, 0)
        return pose

    beats: Beats = [(rest, 0.0)]
    for _ in range(max(1, round(cycles))):
        beats += [(rock(angle), 1.0), (rock(-angle), 2.0)]
    beats.append((rest, 1.0))
    return beats
