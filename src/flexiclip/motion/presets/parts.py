"""Which part a motion moves: the default choice per motion, ``--part``, and the motions a body fits."""

from __future__ import annotations

import numpy as np

from flexiclip.errors import InputError
from flexiclip.motion.presets.posing import BodyFrame
from flexiclip.rig.body import PART_LABELS, Body, BodyPart

__all__ = ["WAVE_LABELS", "FLAP_LABELS", "parse_part", "pick_part", "pick_parts", "fitting_motions"]

#: Parts ``wave`` may move, most wanted first (a tentacle, tail or fin swishes).
WAVE_LABELS = ("arm", "wing", "tentacle", "claw", "tail", "fin", "limb")
#: Mirror pairs ``flap`` may beat, most wanted first.
FLAP_LABELS = ("wing", "arm", "fin", "ear", "claw")
_ONE_PART = {"wave": WAVE_LABELS, "nod": ("head",)}


def parse_part(text: str) -> tuple[str, str | None]:
    """``"left arm"``, ``"left_arm"``, ``"Left-Arm"`` → ``("arm", "left")``; ``"tail"`` → ``("tail", None)``."""
    words = text.strip().lower().replace("_", " ").replace("-", " ").split()
    side = None
    if words and words[0] in ("left", "right"):
        side, words = words[0], words[1:]
    label = " ".join(words)
    if label.endswith("s") and label[:-1] in PART_LABELS:
        label = label[:-1]
    if label not in PART_LABELS:
        raise InputError(f"--part {text!r}: unknown part; use one of {', '.join(PART_LABELS)}, "
                         "optionally after left/right (e.g. 'left arm')")
    return label, side


def _names(body: Body) -> str:
    return ", ".join(p.name for p in body.parts) or "none"


def _asked(name: str, body: Body, part: str) -> list[BodyPart]:
    label, side = parse_part(part)
    found = body.find(label, side)
    if not found:
        raise InputError(f"--motion {name} --part {part!r}: this rig has no such part (its parts: {_names(body)})")
    return found


def _height(p: BodyPart, rest: np.ndarray, frame: BodyFrame) -> float:
    return float(rest[p.tip] @ frame.up)


def pick_part(name: str, body: Body, rest: np.ndarray, frame: BodyFrame, part: str | None = None) -> BodyPart:
    """The one part ``wave`` or ``nod`` moves.

    ``--part`` when given; else the first label of the motion's list that the body
    has, and among several such parts the one whose tip is highest along the body's
    up (an arm already half raised), then the character's right one.

    Raises
    ------
    InputError
        No such part, naming the motions that fit the rig.
    """
    if part is not None:
        found = _asked(name, body, part)
    else:
        found = []
        for label in _ONE_PART[name]:
            found = body.find(label)
            if found:
                break
    if not found:
        want = "head" if name == "nod" else "arm, wing, tentacle, tail or fin"
        fits = [m for m in fitting_motions(body) if m != name]
        raise InputError(f"--motion {name}: this rig has no {want} (its parts: {_names(body)}); "
                         f"motions that fit it: {', '.join(fits)}")
    return max(found, key=lambda p: (round(_height(p, rest, frame), 3), p.side == "right", -p.tip))


def _pair(found: list[BodyPart], rest: np.ndarray, frame: BodyFrame) -> tuple[BodyPart, BodyPart] | None:
    left = [p for p in found if p.side == "left"]
    right = [p for p in found if p.side == "right"]
    if left and right:
        return left[0], right[0]
    centre = rest.mean(axis=0)
    across = sorted(found, key=lambda p: float((rest[p.tip] - centre) @ frame.right))
    if len(across) >= 2 and float((rest[across[0].tip] - centre) @ frame.right) < 0 < float(
            (rest[across[-1].tip] - centre) @ frame.right):
        return across[0], across[-1]
    return None


def pick_parts(name: str, body: Body, rest: np.ndarray, frame: BodyFrame,
               part: str | None = None) -> tuple[BodyPart, BodyPart]:
    """The mirror pair ``flap`` beats: ``--part``'s label, else wings, arms, fins, ears,
    claws — a left and a right one (or two on opposite sides of the body axis)."""
    labels = (parse_part(part)[0],) if part is not None else FLAP_LABELS
    if part is not None:
        _asked(name, body, part)
    for label in labels:
        pair = _pair(body.find(label), rest, frame)
        if pair is not None:
            return pair
    fits = [m for m in fitting_motions(body) if m != name]
    raise InputError(f"--motion {name}: this rig has no mirror pair of wings or arms (its parts: {_names(body)}); "
                     f"motions that fit it: {', '.join(fits)}")


def fitting_motions(body: Body) -> list[str]:
    """The built-in motions this body has parts for (``sway`` and ``jump`` fit any)."""
    have = {p.label for p in body.parts}
    sided = {(p.label, p.side) for p in body.parts}
    fits = ["sway", "jump"]
    if have & set(WAVE_LABELS) or "head" in have:  # with nothing else, the head greets
        fits.append("wave")
    if any((label, "left") in sided and (label, "right") in sided for label in FLAP_LABELS):
        fits.append("flap")
    if "head" in have:
        fits.append("nod")
    if len(body.find("leg")) >= 2:
        fits.append("walk")
    return fits
