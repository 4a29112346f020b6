"""Motions of one part or a pair: ``wave``, ``flap``, ``nod``, and the swish of a tail or tentacle.

Each builder returns *beats*: ``(pose, duration)`` pairs from the rest pose back to
it, the durations relative (the clip is shared out in proportion). The poses are
extremes — a raised hand, the top of a wing beat — so the monotone in-betweens
ease in and out of each one.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from flexiclip.motion.presets.posing import BodyFrame, turn, turn_to
from flexiclip.rig.body import Body, BodyPart

__all__ = ["wave_beats", "flap_beats", "nod_beats", "greet_beats", "swish_beats", "outward_of"]

Pose = NDArray[np.float64]
Beats = list[tuple[Pose, float]]


def outward_of(part: BodyPart, rest: Pose, frame: BodyFrame, body: Body) -> float:
    """+1 when ``part`` reaches out on the viewer's right of the body axis, −1 on its left.

    The axis runs along the body's up through the keypoints' mean. The tip's side decides;
    a tip less than 1e-6 px from the axis leaves it to the base; a base as near too (or
    none) leaves it to the body's facing, and a body without one gives +1.
    """
    centre = rest.mean(axis=0)
    tip = rest[part.tip] - centre
    base = part.pivot(rest)
    across = float(tip @ frame.right)
    if base is not None and abs(across) < 1e-6:
        across = float((base - centre) @ frame.right)
    if abs(across) < 1e-6 and body.facing is not None:
        return 1.0 if body.facing == "right" else -1.0
    return 1.0 if across >= 0 else -1.0


def wave_beats(rest: Pose, body: Body, edges: np.ndarray, frame: BodyFrame, arm: BodyPart,
               cycles: float, amp: float) -> Beats:
    """Raise the hand above the shoulder, wave the forearm to and fro, lower it.

    The upper arm goes to 15° below the body's horizontal on its side (a smaller turn
    at the shoulder, so the shirt there does not tear) and the forearm up to 70° (the
    hand above the shoulder, and lower if it would touch the head); the forearm then
    swings ±25° about the elbow (the upper arm follows through by a fifth of that)
    ``2 + 2 × cycles`` times. A one-bone arm rises as the forearm would (70°, lower
    near the head) and swings as a whole about the shoulder instead.

    The raise taken is the first of the forearm at 70°, 60°, 50°, 40°, 30°, each with the
    upper arm at −15°, −30°, 0°, that keeps every keypoint it moves at least 1.1 head
    lengths (the head's base to its tip) from the head's tip, raised and at both ends of
    the swing; when none does, −15° and 30°. A figure without a head, or with a head
    without a base, has nothing to keep clear of. The forearm is the arm's outer half:
    it turns at chain position ``len(chain) // 2``, the elbow of a two-bone arm.
    """
    out = outward_of(arm, rest, frame, body)
    swing = math.radians(25.0) * amp
    head = body.part("head")
    neck = head.pivot(rest) if head is not None else None
    clear = 1.1 * float(np.linalg.norm(rest[head.tip] - neck)) if head is not None and neck is not None else 0.0
    elbow_at = max(1, len(arm.chain) // 2)  # chain position the forearm turns from

    def pose_for(upper: float, fore: float) -> tuple[Pose, Pose, Pose]:
        if len(arm.chain) >= 2:
            raised = turn_to(rest, body, edges, frame, arm, 0, math.radians(upper), out)
            raised = turn_to(raised, body, edges, frame, arm, elbow_at, math.radians(fore), out)
            swings = []
            for sign in (1.0, -1.0):
                p = turn(raised, body, edges, arm, -sign * out * 0.2 * swing, 0)
                swings.append(turn(p, body, edges, arm, -sign * out * swing, elbow_at))
        else:
            raised = turn_to(rest, body, edges, frame, arm, 0, math.radians(fore), out)
            swings = [turn(raised, body, edges, arm, -sign * out * swing, 0) for sign in (1.0, -1.0)]
        return raised, swings[0], swings[1]

    def clearance(poses: tuple[Pose, ...]) -> float:
        if head is None:
            return math.inf
        moved = [k for k in range(len(rest)) if any(not np.allclose(p[k], rest[k]) for p in poses)]
        if not moved:
            return math.inf
        return min(float(np.linalg.norm(p[moved] - p[head.tip], axis=1).min()) for p in poses)

    # the highest raise whose hand stays clear of the head at both ends of the wave
    choice = None
    for fore in (70.0, 60.0, 50.0, 40.0, 30.0):
        for upper in (-15.0, -30.0, 0.0):
            candidate = pose_for(upper, fore)
            if clearance(candidate) >= clear:
                choice = candidate
                break
        if choice is not None:
            break
    raised, swing_out, swing_in = choice if choice is not None else pose_for(-15.0, 30.0)

    def swung(sign: float) -> Pose:
        return swing_out if sign > 0 else swing_in

    beats: Beats = [(rest, 0.0), (raised, 3.0)]
    extremes = 2 + 2 * max(1, round(cycles))
    for k in range(extremes):
        beats.append((swung(1.0 if k % 2 == 0 else -1.0), 2.0 if k else 1.0))
    beats.append((rest, 3.0))
    return beats


def _straight(rest: Pose, part: BodyPart) -> bool:
    """Whether a jointed part is held out rather than folded back: the angle between its two
    halves (base → middle keypoint → tip) under 60°, at any size."""
    base = part.pivot(rest)
    mid = rest[part.chain[len(part.chain) // 2 - 1]] if len(part.chain) >= 2 else None
    if base is None or mid is None:
        return False
    a, b = mid - base, rest[part.tip] - mid
    na, nb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    return na > 0 and nb > 0 and float(a @ b) / (na * nb) > 0.5


def flap_beats(rest: Pose, body: Body, edges: np.ndarray, frame: BodyFrame, pair: tuple[BodyPart, BodyPart],
               cycles: float, amp: float) -> Beats:
    """Both parts beat in mirror: 35° up, 20° down of rest, twice per cycle; the outer
    half of a jointed part held out straight lags the beat (it trails 10° behind)."""
    up, down, lag = math.radians(35.0) * amp, math.radians(20.0) * amp, math.radians(10.0) * amp

    def beat(angle: float) -> Pose:
        pose = rest
        for part in pair:
            out = outward_of(part, rest, frame, body)
            pose = turn(pose, body, edges, part, -angle * out, 0)
            if len(part.chain) >= 2 and _straight(rest, part):
                pose = turn(pose, body, edges, part, math.copysign(lag, angle) * out, len(part.chain) // 2)
        return pose

    beats: Beats = [(rest, 0.0)]
    for _ in range(2 * max(1, round(cycles))):
        beats += [(beat(up), 1.0), (beat(-down), 1.0)]
    beats.append((rest, 1.0))
    return beats


def nod_beats(rest: Pose, body: Body, edges: np.ndarray, frame: BodyFrame, head: BodyPart,
              cycles: float, amp: float) -> Beats:
    """The head pitches forward and back about the neck, twice per cycle.

    Seen from the side it turns 16° towards where it faces and 6° back. Seen from the
    front or back a forward pitch shows as the head dipping towards the chest (its
    distance from the neck shrinks by 10 %, and so does that of every keypoint that
    hangs from it, hair or a hat) with a 12° tilt, then a small lift the other way.
    """
    pivot = head.pivot(rest)
    dip, back = math.radians(16.0 if body.view == "side" else 12.0) * amp, math.radians(6.0) * amp
    forward = (1.0 if body.facing == "right" else -1.0) if body.view == "side" else 1.0

    def pitch(angle: float, shrink: float) -> Pose:
        # forward on the right-facing side is clockwise on screen (the face goes down)
        pose = turn(rest, body, edges, head, angle * forward, 0)
        if pivot is not None and shrink != 1.0:
            moved = [k for k in range(len(rest)) if not np.allclose(pose[k], rest[k]) or k in head.chain]
            pose = pose.copy()
            pose[moved] = pivot + (pose[moved] - pivot) * shrink
        return pose

    shrink = 1.0 - (0.10 * amp if body.view != "side" else 0.0)
    beats: Beats = [(rest, 0.0)]
    for _ in range(2 * max(1, round(cycles))):
        beats += [(pitch(dip, shrink), 2.0), (pitch(-back, 1.0), 1.5)]
    beats.append((rest, 1.5))
    return beats


def greet_beats(rest: Pose, body: Body, edges: np.ndarray, frame: BodyFrame, head: BodyPart,
                cycles: float, amp: float) -> Beats:
    """A wave for a body with nothing to wave: the head tilts ±14° to either side, four
    times, about the neck."""
    tilt = math.radians(14.0) * amp
    beats: Beats = [(rest, 0.0)]
    for k in range(2 + 2 * max(1, round(cycles))):
        beats.append((turn(rest, body, edges, head, tilt if k % 2 == 0 else -tilt, 0), 2.0 if k else 1.5))
    beats.append((rest, 1.5))
    return beats


def swish_beats(rest: Pose, body: Body, edges: np.ndarray, frame: BodyFrame, part: BodyPart,
                cycles: float, amp: float) -> Beats:
    """A travelling wave along a tail, fin or tentacle: joint ``j`` of ``J`` turns
    ±18°·(j + 1)/J, a quarter beat after the one before, so the root stays calm and
    the tip follows through."""
    joints = len(part.chain)
    top = math.radians(18.0) * amp
    beats: Beats = [(rest, 0.0)]
    steps = 4 * max(1, round(cycles))
    for s in range(1, steps + 1):
        pose = rest
        for j in range(joints):
            phase = 2 * math.pi * s / 4 - j * math.pi / 2
            pose = turn(pose, body, edges, part, top * (j + 1) / joints * math.sin(phase), j)
        beats.append((pose, 1.0))
    beats.append((rest, 1.0))
    return beats
