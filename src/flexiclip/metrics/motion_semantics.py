"""Does a clip read as its motion's name? Semantic checks of issue 20 on keypoint trajectories.

The checks need the keypoints' body roles
(:class:`flexiclip.metrics.body_roles.BodyRoles`, with tables for the AniClipart
humans, Pip, the bundled girl and robot). Conventions, in canvas pixels (y down):

* **up** ``u``: the unit vector from the hips' midpoint to the shoulders' at
  rest; *heights* are projections on ``u``; the **torso** of a frame is its
  hips-midpoint → shoulders-midpoint vector; the **neck** is the shoulders'
  midpoint.
* **figure height** ``H``: the extent of the rest keypoints along ``u``; every
  distance threshold is a fraction of it.
* bone **angles** are signed, in degrees, unwrapped over the frames; *relative
  to the torso* means measured from the same frame's torso, so a whole-body
  rotation does not count as a limb's motion.
* a **swing** count uses turning points with hysteresis ``h``: a direction
  reversal is counted at an extreme that lies at least ``h`` beyond the
  previous extreme and that the signal then leaves by at least ``h`` (every
  leg of the zig-zag spans ``≥ h``).

The checks, each with its documented constants:

========  =================================================================
nod       the head (neck → head, relative to the torso) turns ≥ ``NOD_MIN_DEG``
          (max − min), and every arm and leg bone's angle range (relative to
          the torso) is smaller than the head's.
wave      one arm — forearm (elbow → wrist; the whole arm where there is no
          elbow) or whole arm (shoulder → wrist), relative to the torso —
          makes ≥ ``WAVE_MIN_REVERSALS`` reversals with hysteresis
          ``WAVE_SWING_DEG``; that arm's wrist reaches its shoulder's height
          (within ``WAVE_HAND_TOLERANCE·H``) in some frame; and no knee or
          ankle moves more than ``WAVE_LEG_STILL·H`` relative to the hips
          (the in-betweens of keypoints that no key pose moves drift by up
          to ~3 % of ``H``: 2.6 px on Pip at 128 px).
walk      steps for the rest pose's view — side view when the rest shoulders
          and hips are both narrower (across ``u``) than ``SIDE_VIEW_WIDTH``
          × the torso, else front: side, legs in antiphase (thigh angles
          relative to the torso with correlation ≤ ``WALK_ANTIPHASE_CORR``,
          each ranging ≥ ``WALK_SWING_DEG``); front, alternate lifts (ankle
          heights above rest, relative to the hips, with negative
          correlation, each lifting ≥ ``WALK_LIFT·leg``, ``leg`` the rest hip
          → ankle distance, and at its highest moving sideways, across ``u``
          and relative to the hips, at most ``WALK_LIFT_SIDEWAYS`` × its lift:
          antiphase thighs seen from the front are a plié, a splay or a
          scissor, not steps). And the hips bob: their height makes ≥ 1
          reversal with hysteresis ``WALK_BOB·H``.
jump      the hips rise ≥ ``JUMP_RISE·H`` above rest at the peak; before or
          after the peak they dip ≥ ``JUMP_DIP·H`` below rest (crouch or
          landing squash); at the peak both ankles are ≥
          ``JUMP_CLEARANCE·H`` above their rest height.
flap      both arms (shoulder → wrist, relative to the torso) range ≥
          ``FLAP_MIN_DEG`` and mirror each other: correlation of
          ``θL − θL₀`` with ``−(θR − θR₀)`` ≥ ``FLAP_MIRROR_CORR``.
sway      the torso (relative to its rest direction) ranges ≥ ``SWAY_MIN_DEG``
          while the ankles' midpoint moves ≤ ``SWAY_PLANTED·H`` from rest.
========  =================================================================
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexiclip.metrics._arrays import ArrayLike, as_points
from flexiclip.metrics.body_roles import BodyRoles, BodyTrack, signed_angle, span
from flexiclip.runs.layout import require_run_dir
from flexiclip.runs.read import read_keypoints

__all__ = [
    "MOTION_CHECKS",
    "SemanticCheck",
    "check_motion",
    "check_run",
    "rest_view",
    "reversals",
]

NOD_MIN_DEG = 8.0
WAVE_SWING_DEG = 25.0
WAVE_MIN_REVERSALS = 3
WAVE_HAND_TOLERANCE = 0.01
WAVE_LEG_STILL = 0.05
WALK_ANTIPHASE_CORR = -0.5
WALK_SWING_DEG = 10.0
WALK_LIFT = 0.08
WALK_LIFT_SIDEWAYS = 1.0
WALK_BOB = 0.015
JUMP_RISE = 0.08
JUMP_DIP = 0.02
JUMP_CLEARANCE = 0.02
FLAP_MIN_DEG = 20.0
FLAP_MIRROR_CORR = 0.8
SWAY_MIN_DEG = 4.0
SWAY_PLANTED = 0.03
SIDE_VIEW_WIDTH = 0.3


@dataclass(frozen=True)
class SemanticCheck:
    """Verdict of one motion's semantic check: pass or fail, the numbers behind it and why.

    Attributes
    ----------
    motion : str
    passed : bool
    measures : dict
        The measured numbers (degrees, fractions of ``H``, counts).
    failures : tuple[str, ...]
        One short reason per failed criterion (empty when passed).
    """

    motion: str
    passed: bool
    measures: dict[str, Any]
    failures: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"motion": self.motion, "passed": self.passed, "measures": self.measures,
                "failures": list(self.failures)}


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson correlation; 0 when either signal is constant."""
    a, b = a - a.mean(), b - b.mean()
    den = float(np.sqrt((a * a).sum() * (b * b).sum()))
    return float((a * b).sum() / den) if den > 1e-12 else 0.0


def reversals(signal: np.ndarray, hysteresis: float) -> list[int]:
    """Frames of the direction reversals of ``signal`` whose zig-zag legs all span ``≥ hysteresis``.

    Parameters
    ----------
    signal : np.ndarray
        ``(N,)`` values.
    hysteresis : float
        Smallest leg, same unit.

    Returns
    -------
    list[int]
        Frame of each turning extreme, in order (the first leg starts at the
        running minimum or maximum before it; the last leg may end anywhere).
    """
    turns: list[int] = []
    lo = hi = 0
    direction = 0
    for i in range(1, len(signal)):
        x = signal[i]
        if direction == 0:
            lo = i if x < signal[lo] else lo
            hi = i if x > signal[hi] else hi
            if x - signal[lo] >= hysteresis:
                direction, hi = 1, i
            elif signal[hi] - x >= hysteresis:
                direction, lo = -1, i
        elif direction > 0:
            if x > signal[hi]:
                hi = i
            elif signal[hi] - x >= hysteresis:
                turns.append(hi)
                direction, lo = -1, i
        else:
            if x < signal[lo]:
                lo = i
            elif x - signal[lo] >= hysteresis:
                turns.append(lo)
                direction, hi = 1, i
    return turns


def _verdict(motion: str, measures: dict[str, Any], criteria: dict[str, bool]) -> SemanticCheck:
    failures = tuple(name for name, ok in criteria.items() if not ok)
    rounded = {k: round(v, 3) if isinstance(v, float) else v for k, v in measures.items()}
    return SemanticCheck(motion, not failures, rounded, failures)


def check_nod(body: BodyTrack) -> SemanticCheck:
    """Nod: the head turns about the neck, the limbs stay quieter."""
    head = span(signed_angle(body.kp[:, body.roles.head] - body.neck, body.torso))
    bones = body.bone_ranges()
    limb = max(bones.values())
    loudest = max(bones, key=lambda k: bones[k])
    return _verdict("nod", {"head_turn_deg": head, "max_limb_deg": limb, "loudest_bone": loudest},
                    {f"head turns >= {NOD_MIN_DEG} deg": head >= NOD_MIN_DEG,
                     "limbs quieter than the head": limb < head})


def _wave_arm(body: BodyTrack, side: str) -> dict[str, Any]:
    shoulder, elbow, wrist = body.arm(side)
    forearm = body.rel_angle(shoulder if elbow is None else elbow, wrist)
    whole = body.rel_angle(shoulder, wrist)
    n_rev = max(len(reversals(forearm, WAVE_SWING_DEG)), len(reversals(whole, WAVE_SWING_DEG)))
    hand = (body.kp[:, wrist] - body.kp[:, shoulder]) @ body.up
    return {"arm": side, "reversals": n_rev, "forearm_range_deg": span(forearm), "arm_range_deg": span(whole),
            "hand_above_shoulder": float(hand.max() / body.height)}


def check_wave(body: BodyTrack) -> SemanticCheck:
    """Wave: an arm swings back and forth, its hand reaches shoulder height, the legs stay still."""
    arms = [_wave_arm(body, side) for side in ("left", "right")]

    def arm_ok(a: dict[str, Any]) -> bool:
        return a["reversals"] >= WAVE_MIN_REVERSALS and a["hand_above_shoulder"] >= -WAVE_HAND_TOLERANCE

    moving = max(arms, key=lambda a: max(a["forearm_range_deg"], a["arm_range_deg"]))
    arm = next((a for a in arms if arm_ok(a)), moving)
    legs = [i for side in ("left", "right") for i in body.leg(side)[1:] if i is not None]
    rel = body.kp[:, legs] - body.pelvis[:, None]
    leg_move = float(np.linalg.norm(rel - (body.rest[legs] - body.rest_pelvis), axis=-1).max() / body.height)
    return _verdict("wave", {**arm, "leg_motion": leg_move},
                    {f"arm reverses >= {WAVE_MIN_REVERSALS} times by >= {WAVE_SWING_DEG} deg":
                         arm["reversals"] >= WAVE_MIN_REVERSALS,
                     "hand reaches shoulder height": arm["hand_above_shoulder"] >= -WAVE_HAND_TOLERANCE,
                     f"legs move < {WAVE_LEG_STILL} H": leg_move < WAVE_LEG_STILL})


def rest_view(body: BodyTrack) -> str:
    """``"side"`` when the rest shoulders and hips are both narrower than ``SIDE_VIEW_WIDTH`` ×
    torso, else ``"front"``."""
    across = body.across
    torso = float(np.linalg.norm(body.rest[body.roles.left_shoulder] + body.rest[body.roles.right_shoulder]
                                 - 2.0 * body.rest_pelvis)) / 2.0
    r = body.roles
    width = max(abs(float((body.rest[r.left_shoulder] - body.rest[r.right_shoulder]) @ across)),
                abs(float((body.rest[r.left_hip] - body.rest[r.right_hip]) @ across)))
    return "side" if width < SIDE_VIEW_WIDTH * torso else "front"


def check_walk(body: BodyTrack) -> SemanticCheck:
    """Walk: legs in antiphase (side view) or alternate lifts (front view), and a bob."""
    thigh = {s: body.limb_angle(*body.leg(s)) for s in ("left", "right")}
    swing = min(span(thigh["left"]), span(thigh["right"]))
    phase = _corr(thigh["left"], thigh["right"])
    antiphase = phase <= WALK_ANTIPHASE_CORR and swing >= WALK_SWING_DEG

    across = body.across
    lift, lift_frac, sideways = {}, {}, {}
    for s in ("left", "right"):
        hip, _, ankle = body.leg(s)
        moved = (body.kp[:, ankle] - body.pelvis) - (body.rest[ankle] - body.rest_pelvis)
        lift[s] = moved @ body.up
        peak = int(np.argmax(lift[s]))
        lift_frac[s] = float(lift[s][peak]) / max(float(np.linalg.norm(body.rest[ankle] - body.rest[hip])), 1e-9)
        sideways[s] = abs(float(moved[peak] @ across)) / max(float(lift[s][peak]), 1e-9)
    lift_corr = _corr(lift["left"], lift["right"])
    alternate = (lift_corr < 0.0 and min(lift_frac.values()) >= WALK_LIFT
                 and max(sideways.values()) <= WALK_LIFT_SIDEWAYS)

    view = rest_view(body)
    bob_signal = body.pelvis @ body.up
    bobs = len(reversals(bob_signal, WALK_BOB * body.height))
    steps = antiphase if view == "side" else alternate
    return _verdict("walk", {"view": view, "thigh_corr": phase, "thigh_swing_deg": swing, "antiphase": antiphase,
                             "lift_corr": lift_corr, "lift_of_leg": min(lift_frac.values()),
                             "lift_sideways": max(sideways.values()), "alternate_lifts": alternate,
                             "bob": span(bob_signal) / body.height, "bob_reversals": bobs},
                    {"legs antiphase (side) or alternate lifts (front)": steps,
                     f"hips bob >= {WALK_BOB} H": bobs >= 1})


def check_jump(body: BodyTrack) -> SemanticCheck:
    """Jump: the hips rise, with a crouch or a landing squash, and the feet leave the ground."""
    h = (body.pelvis - body.rest_pelvis) @ body.up / body.height
    peak = int(np.argmax(h))
    crouch = float(-min(0.0, h[:peak].min())) if peak > 0 else 0.0
    squash = float(-min(0.0, h[peak + 1:].min())) if peak + 1 < len(h) else 0.0
    feet = min(float((body.kp[peak, a] - body.rest[a]) @ body.up) / body.height
               for a in (body.roles.left_ankle, body.roles.right_ankle))
    return _verdict("jump", {"rise": float(h[peak]), "peak_frame": peak, "crouch": crouch, "squash": squash,
                             "feet_at_peak": feet},
                    {f"hips rise >= {JUMP_RISE} H": h[peak] >= JUMP_RISE,
                     f"crouch or squash >= {JUMP_DIP} H": max(crouch, squash) >= JUMP_DIP,
                     f"both feet >= {JUMP_CLEARANCE} H up at the peak": feet >= JUMP_CLEARANCE})


def check_flap(body: BodyTrack) -> SemanticCheck:
    """Flap: both arms move in mirror symmetry."""
    theta = {}
    for s in ("left", "right"):
        shoulder, _, wrist = body.arm(s)
        theta[s] = body.rel_angle(shoulder, wrist)
        theta[s] = theta[s] - signed_angle((body.rest[wrist] - body.rest[shoulder])[None], body.up)[0]
    moves = min(span(theta["left"]), span(theta["right"]))
    mirror = _corr(theta["left"], -theta["right"])
    return _verdict("flap", {"arm_range_deg": moves, "mirror_corr": mirror},
                    {f"both arms move >= {FLAP_MIN_DEG} deg": moves >= FLAP_MIN_DEG,
                     f"mirror correlation >= {FLAP_MIRROR_CORR}": mirror >= FLAP_MIRROR_CORR})


def check_sway(body: BodyTrack) -> SemanticCheck:
    """Sway: the body rocks about planted feet."""
    rock = span(signed_angle(body.torso, body.up))
    feet = 0.5 * (body.kp[:, body.roles.left_ankle] + body.kp[:, body.roles.right_ankle])
    rest_feet = 0.5 * (body.rest[body.roles.left_ankle] + body.rest[body.roles.right_ankle])
    slide = float(np.linalg.norm(feet - rest_feet, axis=1).max() / body.height)
    return _verdict("sway", {"rock_deg": rock, "feet_slide": slide},
                    {f"body rocks >= {SWAY_MIN_DEG} deg": rock >= SWAY_MIN_DEG,
                     f"feet move < {SWAY_PLANTED} H": slide <= SWAY_PLANTED})


#: Check of each built-in motion.
MOTION_CHECKS: dict[str, Callable[[BodyTrack], SemanticCheck]] = {
    "nod": check_nod, "wave": check_wave, "walk": check_walk,
    "jump": check_jump, "flap": check_flap, "sway": check_sway,
}


def check_motion(motion: str, keypoints: ArrayLike, roles: BodyRoles, rest: ArrayLike | None = None) -> SemanticCheck:
    """Semantic check of one motion on keypoint trajectories.

    Parameters
    ----------
    motion : str
        A key of :data:`MOTION_CHECKS`.
    keypoints : array-like
        ``(N, M, 2)`` keypoint positions per frame, pixels (y down), ``N ≥ 2``.
    roles : BodyRoles
        Which keypoint is which body part.
    rest : array-like, optional
        ``(M, 2)`` rest pose; default the first frame.

    Returns
    -------
    SemanticCheck

    Raises
    ------
    ValueError
        On an unknown motion, wrong shapes, roles outside ``0..M−1`` or fewer
        than two frames.
    """
    if motion not in MOTION_CHECKS:
        raise ValueError(f"no semantic check for motion {motion!r}; known: {', '.join(MOTION_CHECKS)}")
    kp = as_points(keypoints, "keypoints", 3, "(N, M, 2)")
    rest_kp = kp[0] if rest is None else as_points(rest, "rest", 2, "(M, 2)")
    if kp.shape[0] < 2:
        raise ValueError(f"a semantic check needs at least two frames, got {kp.shape[0]}")
    if rest_kp.shape[0] != kp.shape[1]:
        raise ValueError(f"rest has {rest_kp.shape[0]} keypoints but the frames have {kp.shape[1]}")
    if max(roles.indices()) >= kp.shape[1]:
        raise ValueError(f"the body roles name keypoint {max(roles.indices())} but there are only {kp.shape[1]}")
    return MOTION_CHECKS[motion](BodyTrack(kp, rest_kp, roles))


def check_run(run_dir: str | os.PathLike[str], motion: str, roles: BodyRoles) -> SemanticCheck:
    """:func:`check_motion` on a run folder's ``trajectories.json``, rest from its ``rig.json``.

    Parameters
    ----------
    run_dir : str or PathLike
        The ``--out`` folder of ``flexiclip animate``.
    motion : str
    roles : BodyRoles

    Returns
    -------
    SemanticCheck

    Raises
    ------
    flexiclip.errors.InputError
        If the folder is not a run folder or its trajectories are broken.
    ValueError
        As :func:`check_motion`.
    """
    run = require_run_dir(Path(run_dir))
    keypoints = read_keypoints(run)
    rest = None
    rig_path = run / "rig.json"
    if rig_path.is_file():
        rig_kp = np.asarray(json.loads(rig_path.read_text(encoding="utf-8")).get("keypoints", []), dtype=float)
        if rig_kp.shape == keypoints.shape[1:]:
            rest = rig_kp
    return check_motion(motion, keypoints, roles, rest)
