"""Motions of one part or a pair: ``wave``, ``flap``, ``nod``, and the swish of a tail or tentacle.

Each builder returns *beats*: ``(pose, duration)`` pairs from the rest pose back to
it, the durations relative (the clip is shared out in proportion). The poses are
extremes — a raised hand, the top of a wing beat — so the monotone in-betweens
ease in and out of each one.
"""

from __future__ import annotations

import math

import numpy as np

from flexiclip.motion.presets.posing import BodyFrame, bone_elevation, turn, turn_to
from flexiclip.rig.body import Body, BodyPart

__all__ = ["wave_beats", "flap_beats", "nod_beats", "swish_beats", "outward_of"]

Pose = np.ndarray
Beats = list[tuple[Pose, float]]


def outward_of(part: BodyPart, rest: Pose, frame: BodyFrame, body: Body) -> float:
    """+1 when ``part`` reaches out on the viewer's right of the body axis, −1 on its left."""
    centre = rest.mean(axis=0)
    tip = rest[part.tip] - centre
    base = part.pivot(rest)
    across = float(tip @ frame.right)
    if base is not None and abs(across) < 1e-6:
        across = float((base - centre) @ frame.right)
    if abs(across) < 1e-6 and body.facing is not None:
        return 1.0 if body.facing == "right" else -1.0
    return 1.0 if across >= 0 else -1.0


def _hang(rest: Pose, frame: BodyFrame, part: BodyPart, start: int, outward: float) -> float:
    """Rest elevation of the bone at chain position ``start``."""
    a = part.pivot(rest) if start == 0 else rest[part.chain[start - 1]]
    return bone_elevation(rest, frame, a, rest[part.chain[start]], outward) if a is not None else 0.0


def wave_beats(rest: Pose, body: Body, edges: np.ndarray, frame: BodyFrame, arm: BodyPart,
               cycles: float, amp: float) -> Beats:
    """Raise the hand above the shoulder, wave the forearm to and fro, lower it.

    The upper arm goes to 35° above the body's horizontal on its side and the forearm
    to about 80°; the forearm then swings ±28° about the elbow (the upper arm follows
    through by a fifth of that) ``2 + 2 × cycles`` times. A one-bone arm swings as a
    whole about the shoulder instead.
    """
    out = outward_of(arm, rest, frame, body)
    swing = math.radians(28.0) * amp
    if len(arm.chain) >= 2:
        elbow_at = max(1, len(arm.chain) // 2)  # chain position the forearm turns from
        raised = turn_to(rest, body, edges, frame, arm, 0, math.radians(35.0), out)
        raised = turn_to(raised, body, edges, frame, arm, elbow_at, math.radians(80.0), out)

        def swung(sign: float) -> Pose:
            p = turn(raised, body, edges, arm, -sign * out * 0.2 * swing, 0)
            return turn(p, body, edges, arm, -sign * out * swing, elbow_at)
    else:
        raised = turn_to(rest, body, edges, frame, arm, 0, math.radians(70.0), out)

        def swung(sign: float) -> Pose:
            return turn(raised, body, edges, arm, -sign * out * swing, 0)

    beats: Beats = [(rest, 0.0), (raised, 3.0)]
    extremes = 2 + 2 * max(1, round(cycles))
    for k in range(extremes):
        beats.append((swung(1.0 if k % 2 == 0 else -1.0), 2.0 if k else 1.0))
    beats.append((rest, 3.0))
    return beats


def flap_beats(rest: Pose, body: Body, edges: np.ndarray, frame: BodyFrame, pair: tuple[BodyPart, BodyPart],
               cycles: float, amp: float) -> Beats:
    """Both parts beat in mirror: 45° up, 25° down of rest, twice per cycle; a jointed
    part's outer half lags the beat (it trails 15° behind)."""
    up, down, lag = math.radians(45.0) * amp, math.radians(25.0) * amp, math.radians(15.0) * amp

    def beat(angle: float) -> Pose:
        pose = rest
        for part in pair:
            out = outward_of(part, rest, frame, body)
            pose = turn(pose, body, edges, part, -angle * out, 0)
            if len(part.chain) >= 2:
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
    distance from the neck shrinks by 10 %) with a 12° tilt, then a small lift the
    other way.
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


def swish_beats(rest: Pose, body: Body, edges: np.ndarray, frame: BodyFrame, part: BodyPart,
                cycles: float, amp: float) -> Beats:
    """A travelling wave along a tail, fin or tentacle: each joint turns ±(22°/joint count)
    a quarter beat after the one before, so the tip follows through."""
    joints = len(part.chain)
    each = math.radians(30.0) * amp / max(1, joints) ** 0.5
    beats: Beats = [(rest, 0.0)]
    steps = 4 * max(1, round(cycles))
    for s in range(1, steps + 1):
        pose = rest
        for j in range(joints):
            phase = 2 * math.pi * s / 4 - j * math.pi / 2
            pose = turn(pose, body, edges, part, each * math.sin(phase), j)
        beats.append((pose, 1.0))
    beats.append((rest, 1.0))
    return beats


def rest_elevation(rest: Pose, frame: BodyFrame, part: BodyPart, body: Body) -> float:
    """Elevation of a part's first bone at rest (radians)."""
    return _hang(rest, frame, part, 0, outward_of(part, rest, frame, body))
