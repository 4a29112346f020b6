"""Built-in motions written on body parts (``flexiclip animate --motion``).

Each motion asks the rig's :class:`~flexiclip.rig.body.Body` for the parts it
moves — ``nod`` the head, ``wave`` an arm (a wing, a tentacle, a tail), ``flap``
a mirror pair, ``walk`` and ``jump`` the legs, ``sway`` the whole figure on its
feet — and poses them rigidly (:mod:`~flexiclip.motion.presets.posing`): bones
keep their lengths in every key pose, feet stay planted where the motion says
they touch the ground. The key poses are extremes with relative durations; the
joint-angle in-betweens (:func:`~flexiclip.guidance.keyframes.interpolate_poses`
with the skeleton) ease in and out of them. They are returned as the keyframes
JSON object that ``--keyframes`` reads.
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from flexiclip.errors import InputError
from flexiclip.motion.clip_time import period_frames
from flexiclip.motion.presets.limbs import flap_beats, greet_beats, nod_beats, swish_beats, wave_beats
from flexiclip.motion.presets.parts import WAVE_LABELS, fitting_motions, pick_part, pick_parts
from flexiclip.motion.presets.posing import body_frame
from flexiclip.motion.presets.whole_body import jump_beats, sway_beats, walk_beats
from flexiclip.rig.body import Body
from flexiclip.rig.rig import Rig

__all__ = ["available_motions", "build_keyframes", "fitting_motions", "motion_beats"]

log = logging.getLogger(__name__)

_DESCRIPTIONS = {
    "sway": "the body rocks side to side on its planted feet; the arms lag behind",
    "jump": "crouch, take off, land on planted feet and squash",
    "wave": "a hand rises above the shoulder and waves (a wing, tentacle or tail when there is no arm)",
    "flap": "a mirror pair of wings or arms beats up and down",
    "nod": "the head pitches forward and back about the neck",
    "walk": "steps: legs swing past each other from the side, lift in turn from the front; the body bobs",
}

MOTIONS = tuple(_DESCRIPTIONS)


def available_motions() -> dict[str, str]:
    """Built-in motion names → one-line descriptions."""
    return dict(_DESCRIPTIONS)


def motion_beats(name: str, rig: Rig, body: Body, *, cycles: float = 1.0, amplitude: float = 1.0,
                 part: str | None = None) -> list[tuple[np.ndarray, float]]:
    """The key poses of motion ``name`` and their relative durations.

    Parameters
    ----------
    name : str
        One of :data:`MOTIONS`.
    rig : Rig
        Keypoints ``(M, 2)`` and edges.
    body : Body
        Its labels (:func:`~flexiclip.rig.body_labels.body_of`).
    cycles, amplitude : float
        Repetitions and the scale of every angle and distance.
    part : str or None
        ``--part``: the part to move (``"left arm"``, ``"tail"``), for the motions that
        move one part or a pair.

    Returns
    -------
    list of (np.ndarray, float)
        ``(M, 2)`` poses from rest to rest, each with its duration (the first 0).

    Raises
    ------
    InputError
        The rig has no part the motion can move.
    """
    rest = np.asarray(rig.keypoints, dtype=np.float64)
    edges = np.asarray(rig.edges, dtype=np.int64).reshape(-1, 2)
    frame = body_frame(body, rest)
    legs = body.find("leg")
    arms = body.find("arm")
    if name == "wave":
        head = body.part("head")
        if part is None and head is not None and not any(body.find(label) for label in WAVE_LABELS):
            log.warning("no arm, wing, tentacle, tail or fin to wave: the head greets instead (or pick "
                        "one with --part)")
            return greet_beats(rest, body, edges, frame, head, cycles, amplitude)
        chosen = pick_part(name, body, rest, frame, part)
        if chosen.label in ("tail", "tentacle", "fin") and len(chosen.chain) >= 2:
            return swish_beats(rest, body, edges, frame, chosen, cycles, amplitude)
        return wave_beats(rest, body, edges, frame, chosen, cycles, amplitude)
    if name == "flap":
        a, b = pick_parts(name, body, rest, frame, part)
        return flap_beats(rest, body, edges, frame, (a, b), cycles, amplitude)
    if name == "nod":
        return nod_beats(rest, body, edges, frame, pick_part(name, body, rest, frame, part), cycles, amplitude)
    if name == "walk":
        if len(legs) < 2:
            raise _no_part(name, body, "two legs")
        return walk_beats(rest, body, edges, frame, legs, arms, cycles, amplitude)
    if name == "jump":
        return jump_beats(rest, body, edges, frame, legs, arms, cycles, amplitude)
    if name == "sway":
        return sway_beats(rest, body, edges, frame, legs, arms, cycles, amplitude)
    raise InputError(f"unknown motion {name!r}; choose from {', '.join(MOTIONS)} (see `flexiclip motions`)")


def _no_part(name: str, body: Body, what: str) -> InputError:
    fits = [m for m in fitting_motions(body) if m != name]
    return InputError(f"--motion {name}: this rig has no {what}; motions that fit it: {', '.join(fits)}")


def _key_times(durations: list[float], frames: int) -> np.ndarray:
    """Key frame positions from relative durations: shared out over the loop's period of
    ``frames`` frames (:mod:`flexiclip.motion.clip_time`; the last key, at ``frames``, is
    the next period's frame 0), rounded."""
    cum = np.cumsum(durations)
    t = cum / cum[-1] * period_frames(frames, True)
    at: np.ndarray = np.round(t).astype(np.int64)
    return at


def build_keyframes(name: str, rig: Rig, *, frames: int, cycles: float = 1.0, amplitude: float = 1.0,
                    size: int | None = None, body: Body | None = None, part: str | None = None) -> dict[str, Any]:
    """Key poses of built-in motion ``name`` for ``rig``, as a keyframes JSON object.

    Parameters
    ----------
    name : str
        One of :func:`available_motions`.
    rig : Rig
        Any rig (AniClipart, rig.json or automatic), keypoints in canvas px.
    frames : int
        Frames of the clip (``N ≥ 2``); key times fall on frames, and keys that would
        share a frame with an earlier one are dropped.
    cycles : float
        Repetitions (waves, beats, nods, strides, hops), ≥ 1 after rounding.
    amplitude : float
        Scale of every angle and distance (1 = the defaults).
    size : int or None
        Canvas size the keypoints refer to, written into the object.
    body : Body or None
        The rig's labels; ``None`` reads or infers them (:func:`~flexiclip.rig.body_labels.body_of`).
    part : str or None
        ``--part``.

    Returns
    -------
    dict
        ``{"format": "flexiclip-keyframes", "version": 1, "size", "loop": true,
        "motion", "keyframes": [{"t", "keypoints"}, ...]}``; the first and last keys
        are the rest pose.

    Raises
    ------
    InputError
        Unknown motion, bad numbers, or a rig without the part the motion needs.
    """
    if name not in _DESCRIPTIONS:
        raise InputError(f"unknown motion {name!r}; choose from {', '.join(MOTIONS)} (see `flexiclip motions`)")
    if frames < 2:
        raise InputError(f"a motion needs at least 2 frames, got {frames}")
    if not (cycles > 0 and amplitude > 0 and math.isfinite(cycles) and math.isfinite(amplitude)):
        raise InputError("--cycles and --amplitude must be positive numbers")
    rest = np.asarray(rig.keypoints, dtype=np.float64)
    if rest.ndim != 2 or rest.shape[0] < 1:
        raise InputError(f"--motion {name}: the rig has no keypoints")
    if body is None:
        from flexiclip.rig.body_labels import body_of

        body = body_of(rig, size=size)
    beats = motion_beats(name, rig, body, cycles=cycles, amplitude=amplitude, part=part)
    poses = [p for p, _ in beats]
    poses[0] = poses[-1] = rest
    at = _key_times([d for _, d in beats], frames)
    keep = np.concatenate([[True], np.diff(at) > 0])  # the first key on each frame (``at`` never falls)
    keep[at == at[-1]] = False  # the last key wins its frame, from every key before it there
    keep[-1] = True
    times = at[keep] / float(period_frames(frames, True))
    kept = [p for p, k in zip(poses, keep) if k]
    if not all(np.isfinite(p).all() for p in kept):
        raise InputError(f"--motion {name}: the key poses are not finite for this rig")
    doc: dict[str, Any] = {"format": "flexiclip-keyframes", "version": 1, "loop": True, "motion": name,
                 "keyframes": [{"t": float(t), "keypoints": p.tolist()} for t, p in zip(times, kept)]}
    if part is not None:
        doc["part"] = part
    if size is not None:
        doc["size"] = int(size)
    return doc
