"""Built-in motions: key poses built from a rig's skeleton graph (``flexiclip animate --motion``).

Every preset turns the rig into a few key poses made of rigid motions only —
rotations of limbs about their base (:mod:`flexiclip.rig.limb_chains`) and rigid
motions of the whole figure — so every skeleton edge keeps its length (to
rounding). The key poses are returned as the keyframes JSON object that
``--keyframes`` reads (absolute keypoints, looping, evenly spaced keys snapped
to frame times) and run through keyframes guidance.

Geometry: the *centre* is the keypoint centroid; *upper* limbs hang from a base
above the mean height of all limbs' bases (shoulders), *lower* limbs from one
below it (hips); a limb's *side* is the sign of its
tip's x offset from the centre. Angles are in screen axes (y down).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from flexiclip.errors import InputError
from flexiclip.rig.limb_chains import Limb, limb_chains, rotate_about
from flexiclip.rig.rig import Rig

__all__ = ["available_motions", "build_keyframes", "limb_length", "wave_limb"]

_DESCRIPTIONS = {
    "sway": "the whole figure rocks side to side about its lowest point",
    "jump": "crouch-free hop: rises, falls and squashes on landing (lower limbs splay)",
    "wave": "the limb farthest from the body's centre (not the head) is raised, then waved twice per cycle",
    "flap": "two symmetric limbs (wings, arms) beat up and down together",
    "nod": "the top limb (head) tips forward and back",
    "walk": "the limbs below the centre swing alternately while the body bobs",
}

Pose = np.ndarray  # (M, 2)


def available_motions() -> dict[str, str]:
    """Built-in motion names → one-line descriptions."""
    return dict(_DESCRIPTIONS)


# ------------------------------------------------------------------ rig geometry
def _limb_angle(rest: np.ndarray, limb: Limb, pivot: int | None = None) -> float:
    d = rest[limb.tip] - rest[limb.base if pivot is None else pivot]
    return math.atan2(d[1], d[0])


def _shoulder(limb: Limb) -> int | None:
    """Where a limb is raised from: its first keypoint when the chain has three or more
    (the first link is a collarbone or a hip bone), else its base (``None``)."""
    return limb.chain[0] if len(limb.chain) >= 3 else None


def _elbow(limb: Limb) -> int | None:
    """Where a raised limb waves from: the middle joint of its moving part."""
    moving = limb.chain[1:] if len(limb.chain) >= 3 else limb.chain
    return moving[len(moving) // 2 - 1] if len(moving) >= 2 else _shoulder(limb)


def _rotate_limb(pose: Pose, limb: Limb, angle: float, pivot: int | None = None) -> Pose:
    """Rotate the limb (from ``pivot``, a chain keypoint or the base, outwards) by ``angle``."""
    out: Pose = pose.copy()
    start = 0 if pivot is None or pivot == limb.base else limb.chain.index(pivot) + 1
    moving = list(limb.chain[start:])
    centre = pose[limb.base if pivot is None else pivot]
    if moving:
        out[moving] = rotate_about(pose[moving], centre, angle)
    return out


def _limbs(rig: Rig) -> list[Limb]:
    return limb_chains(rig.edges, rig.num_keypoints)


def _centre(rest: np.ndarray) -> np.ndarray:
    centre: np.ndarray = rest.mean(axis=0)
    return centre


def _need(limbs: list[Limb], motion: str, what: str) -> list[Limb]:
    if not limbs:
        raise InputError(f"--motion {motion}: the rig has no {what} to move (its skeleton has no usable limb); "
                         "use another motion or a rig with limbs")
    return limbs


def _base_level(rest: np.ndarray, limbs: list[Limb]) -> float:
    """Mean height of the limbs' bases: shoulders lie above it, hips below."""
    return float(np.mean([rest[lb.base, 1] for lb in limbs]))


def _upper_first(rest: np.ndarray, limbs: list[Limb]) -> list[Limb]:
    level = _base_level(rest, limbs) if limbs else 0.0
    upper = [lb for lb in limbs if rest[lb.base, 1] < level - 1e-9]
    return upper or limbs


def _lower(rest: np.ndarray, limbs: list[Limb]) -> list[Limb]:
    level = _base_level(rest, limbs) if limbs else 0.0
    return [lb for lb in limbs if rest[lb.base, 1] > level + 1e-9]


def _side(rest: np.ndarray, limb: Limb) -> float:
    dx = rest[limb.tip, 0] - _centre(rest)[0]
    return 1.0 if dx >= 0 else -1.0


def _raise_turn(rest: np.ndarray, limb: Limb, target_deg: float) -> float:
    """Signed rotation (the shorter way) that turns the limb to ``target_deg`` above horizontal on its side."""
    side = _side(rest, limb)
    target = math.radians(-target_deg) if side > 0 else math.pi + math.radians(target_deg)  # y down
    return (target - _limb_angle(rest, limb, _shoulder(limb)) + math.pi) % (2 * math.pi) - math.pi


def _upright(rest: np.ndarray, limb: Limb) -> bool:
    """Whether the limb points within 35° of straight up (a head or a neck, not an arm)."""
    return abs(_limb_angle(rest, limb) + math.pi / 2) < math.radians(35.0)


# ------------------------------------------------------------------ the presets
def _sway(rig: Rig, cycles: float, amp: float) -> list[Pose]:
    rest = rig.keypoints
    base = rest[int(np.argmax(rest[:, 1]))]
    a = math.radians(7.0) * amp
    keys = [rest]
    for _ in range(max(1, round(cycles))):
        keys += [rotate_about(rest, base, a), rotate_about(rest, base, -a)]
    return keys + [rest]


def _jump(rig: Rig, cycles: float, amp: float) -> list[Pose]:
    rest = rig.keypoints
    height = rest[:, 1].max() - rest[:, 1].min()
    lift = np.array([0.0, -0.15 * height * amp])
    legs = _lower(rest, _limbs(rig))
    drop = 0.05 * height * amp
    squash = rest + np.array([0.0, drop])
    for leg in legs:  # splay the lower limbs outwards so their tips stay on the ground
        d = rest[leg.tip] - rest[leg.base]
        length = float(np.linalg.norm(d))
        if length <= 1e-9:
            continue
        now = math.atan2(d[1], d[0])
        want = math.asin(max(-1.0, min(1.0, (d[1] - drop) / length)))
        want = want if d[0] >= 0 else math.pi - want
        turn = (want - now + math.pi) % (2 * math.pi) - math.pi
        squash = _rotate_limb(squash, leg, turn)
    keys = [rest]
    for _ in range(max(1, round(cycles))):
        keys += [rest + lift, rest, squash, rest]
    return keys


def limb_length(rest: np.ndarray, limb: Limb) -> float:
    """Length of a limb along its bones, base to tip (px)."""
    path = rest[[limb.base, *limb.chain]]
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def wave_limb(rest: np.ndarray, limbs: list[Limb]) -> Limb:
    """The limb ``wave`` moves: among the long limbs (at least half the longest one's
    length: not an ear or a finger), the upper ones that are not upright (a head), the
    one whose tip is farthest from the centre (fallbacks: all long limbs).

    Parameters
    ----------
    rest : np.ndarray
        ``(M, 2)`` rest keypoints.
    limbs : list[Limb]
        Non-empty, from :func:`~flexiclip.rig.limb_chains.limb_chains`.
    """
    rest = np.asarray(rest, dtype=np.float64)
    longest = max(limb_length(rest, lb) for lb in limbs)
    limbs = [lb for lb in limbs if limb_length(rest, lb) >= 0.5 * longest]
    limbs = _upper_first(rest, limbs)
    limbs = [lb for lb in limbs if not _upright(rest, lb)] or limbs
    c = _centre(rest)
    return max(limbs, key=lambda lb: (float(np.linalg.norm(rest[lb.tip] - c)), -lb.tip))


def _wave(rig: Rig, cycles: float, amp: float) -> list[Pose]:
    rest = rig.keypoints
    limb = wave_limb(rest, _need(_limbs(rig), "wave", "limb"))
    raised = _rotate_limb(rest, limb, amp * _raise_turn(rest, limb, 50.0), _shoulder(limb))
    pivot = _elbow(limb)
    swing = math.radians(25.0) * amp * -_side(rest, limb)
    keys = [rest, raised]
    for _ in range(max(1, round(2 * cycles))):
        keys += [_rotate_limb(raised, limb, swing, pivot), _rotate_limb(raised, limb, -swing, pivot)]
    return keys + [rest]


def _mirror_pair(rest: np.ndarray, limbs: list[Limb]) -> tuple[Limb, Limb] | None:
    c = _centre(rest)
    scale = float(np.ptp(rest, axis=0).max()) or 1.0
    best, pair = math.inf, None
    for i, a in enumerate(limbs):
        for b in limbs[i + 1:]:
            ta, tb = rest[a.tip] - c, rest[b.tip] - c
            if ta[0] * tb[0] >= 0:
                continue
            cost = (abs(ta[0] + tb[0]) + abs(ta[1] - tb[1])) / scale + 0.5 * abs(len(a.chain) - len(b.chain))
            cost -= 0.1 * (abs(ta[0]) + abs(tb[0])) / scale  # prefer wide pairs (wings, arms)
            if cost < best:
                best, pair = cost, (a, b)
    return pair


def _flap(rig: Rig, cycles: float, amp: float) -> list[Pose]:
    rest = rig.keypoints
    limbs = _need(_limbs(rig), "flap", "limb")
    pair = _mirror_pair(rest, _upper_first(rest, limbs)) or _mirror_pair(rest, limbs)
    if pair is None:
        raise InputError("--motion flap: the rig has no pair of limbs on opposite sides to flap")
    up = math.radians(40.0) * amp
    down = math.radians(20.0) * amp

    def beat(angle: float) -> Pose:
        pose = rest
        for limb in pair:  # up = away from the ground on both sides (mirror angles)
            pose = _rotate_limb(pose, limb, -angle * _side(rest, limb), _shoulder(limb))
        return pose

    keys = [rest]
    for _ in range(max(1, round(2 * cycles))):
        keys += [beat(up), beat(-down)]
    return keys + [rest]


def _nod(rig: Rig, cycles: float, amp: float) -> list[Pose]:
    rest = rig.keypoints
    limbs = _need(_limbs(rig), "nod", "limb")
    head = min(limbs, key=lambda lb: (float(rest[lb.tip, 1]), lb.tip))
    a = math.radians(15.0) * amp
    keys = [rest]
    for _ in range(max(1, round(2 * cycles))):
        keys += [_rotate_limb(rest, head, a), _rotate_limb(rest, head, -0.5 * a)]
    return keys + [rest]


def _walk(rig: Rig, cycles: float, amp: float) -> list[Pose]:
    rest = rig.keypoints
    limbs = _need(_limbs(rig), "walk", "limb")
    lower = _lower(rest, limbs) or limbs  # else the lowest ones
    legs = sorted(lower, key=lambda lb: (-rest[lb.tip, 1], lb.tip))[:2]
    legs.sort(key=lambda lb: rest[lb.tip, 0])
    a = math.radians(18.0) * amp
    bob = np.array([0.0, 0.03 * (rest[:, 1].max() - rest[:, 1].min()) * amp])

    def stride(sign: float) -> Pose:
        pose = rest
        for k, leg in enumerate(legs):
            pose = _rotate_limb(pose, leg, sign * a * (1.0 if k == 0 else -1.0))
        moved: Pose = pose + bob
        return moved

    keys = [rest]
    for _ in range(max(1, round(2 * cycles))):
        keys += [stride(1.0), rest - bob, stride(-1.0), rest - bob]
    return keys[:-1] + [rest]


_BUILDERS: dict[str, Callable[[Rig, float, float], list[Pose]]] = {
    "sway": _sway, "jump": _jump, "wave": _wave, "flap": _flap, "nod": _nod, "walk": _walk,
}


# ------------------------------------------------------------------ public entry
def _in_canvas(keys: list[Pose], lo: np.ndarray, hi: np.ndarray) -> bool:
    stack = np.stack(keys)
    return bool(np.isfinite(stack).all() and (stack >= lo).all() and (stack <= hi).all())


def build_keyframes(name: str, rig: Rig, *, frames: int, cycles: float = 1.0, amplitude: float = 1.0,
                    size: int | None = None) -> dict[str, Any]:
    """Key poses of built-in motion ``name`` for ``rig``, as a keyframes JSON object.

    Parameters
    ----------
    name : str
        One of :func:`available_motions`.
    rig : Rig
        Any rig (AniClipart, rig.json or automatic), keypoints in canvas px.
    frames : int
        Frames of the clip (``N ≥ 2``); key times are snapped to frame times.
    cycles : float
        Repetitions (sways, hops, pairs of waves / flaps / nods, strides), ≥ 1 after rounding.
    amplitude : float
        Scale of every angle and distance (1 = the defaults above).
    size : int | None
        Canvas size of the rig's coordinates. Key poses are kept at least 2 % of
        it inside the canvas, or half the rest pose's distance to the border when
        that is less (the amplitude is reduced until they are); ``None``
        uses the rig's bounding box grown by half its extent instead.

    Returns
    -------
    dict
        ``{"format": "flexiclip-keyframes", "version": 1, "size", "loop": true,
        "motion", "keyframes": [{"t", "keypoints"}, ...]}``; the first and last
        keys are the rest pose.

    Raises
    ------
    InputError
        Unknown motion, a rig without the limbs the motion needs, or no amplitude
        that keeps the poses in the canvas.
    """
    if name not in _BUILDERS:
        raise InputError(f"unknown motion {name!r}; choose from {', '.join(_BUILDERS)} (see `flexiclip motions`)")
    if frames < 2:
        raise InputError(f"a motion needs at least 2 frames, got {frames}")
    if not (cycles > 0 and amplitude > 0 and math.isfinite(cycles) and math.isfinite(amplitude)):
        raise InputError("--cycles and --amplitude must be positive numbers")
    rest = np.asarray(rig.keypoints, dtype=np.float64)
    if rest.ndim != 2 or rest.shape[0] < 1:
        raise InputError(f"--motion {name}: the rig has no keypoints")
    rig = Rig(rest, np.asarray(rig.edges, dtype=np.int64).reshape(-1, 2), rig.layers, rig.source)
    if size is not None:
        # a rest pose near the border may go half its way there
        lo = np.minimum(np.full(2, 0.02 * size), 0.5 * rest.min(0))
        hi = np.maximum(np.full(2, 0.98 * size), 0.5 * (rest.max(0) + size))
    else:
        ext = np.ptp(rest, axis=0)
        lo, hi = rest.min(0) - 0.5 * ext, rest.max(0) + 0.5 * ext
    amp = float(amplitude)
    for _ in range(12):
        keys = _BUILDERS[name](rig, float(cycles), amp)
        if _in_canvas(keys, lo, hi):
            break
        amp *= 0.8
    else:
        raise InputError(f"--motion {name}: no amplitude keeps the key poses inside the canvas")
    keys[0] = keys[-1] = rest
    n = len(keys)
    times = np.round(np.linspace(0.0, 1.0, n) * (frames - 1)) / (frames - 1)
    keep = np.concatenate([[True], np.diff(times) > 0])  # too few frames: drop keys sharing a frame
    keep[-1] = True
    keys = [k for k, kept in zip(keys, keep) if kept]
    times = times[keep]
    if times[-2] == times[-1]:
        keys, times = keys[:-2] + keys[-1:], np.concatenate([times[:-2], times[-1:]])
    doc = {"format": "flexiclip-keyframes", "version": 1, "loop": True, "motion": name,
           "keyframes": [{"t": float(t), "keypoints": k.tolist()} for t, k in zip(times, keys)]}
    if size is not None:
        doc["size"] = int(size)
    return doc
