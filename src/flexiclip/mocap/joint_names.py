"""Joint names of mocap skeletons and 2D pose layouts → the canonical joints retargeting uses.

Canonical joints (:data:`CANONICAL`) are the names :mod:`flexiclip.rig.human_template`
gives rig keypoints: ``head``, ``neck`` (the shoulders' midpoint), ``pelvis``
(the hips' midpoint), and per side ``shoulder, elbow, wrist, hand, hip, knee,
ankle, foot`` (``left_`` is the character's left).

Name families
-------------
A source name is normalised first: a namespace up to the last ``:`` is dropped
(``mixamorig:LeftArm``, ``mixamorig1:LeftArm``), as is a ``mixamorig_`` prefix;
the side is read from a ``Left``/``Right`` word or an ``L``/``R`` token at
either end (``LeftArm``, ``L_Elbow``, ``upperarm_l``, ``Bip01 L Forearm``,
``lhumerus``); the rest is lower-cased without separators. Per canonical joint
the first base name found on that side wins (:data:`BASE_NAMES`), which sorts
out the families' clashes:

* **Mixamo** (and CMU's BVH conversions): ``Arm/ForeArm/Hand``,
  ``UpLeg/Leg/Foot/ToeBase``; ``LeftShoulder`` is the clavicle, ignored because
  ``LeftArm`` exists.
* **CMU joint names**: ``Shoulder/Elbow/Wrist``, ``Hip/Knee/Ankle``.
* **Rokoko** (Studio and its Blender plug-in): ``UpperArm/LowerArm`` or
  ``Arm/ForeArm``, ``Thigh/Shin`` or ``UpLeg/Leg``, ``Foot/Toe``.
* **CMU ASF** names: ``humerus/radius/wrist``, ``femur/tibia/foot/toes``.
* 2D layouts by index: OpenPose BODY_25 and COCO-18, COCO-17 and MediaPipe
  Pose's 33 landmarks (:data:`LAYOUTS`).
"""

from __future__ import annotations

import re

__all__ = ["BASE_NAMES", "CANONICAL", "LAYOUTS", "SIDED", "family_of", "match_names", "split_name"]

SIDED: tuple[str, ...] = ("shoulder", "elbow", "wrist", "hand", "hip", "knee", "ankle", "foot")
CANONICAL: tuple[str, ...] = ("pelvis", "neck", "head",
                              *(f"{s}_{j}" for s in ("left", "right") for j in SIDED))

#: Canonical joint (side-less) → normalised base names, first found wins.
BASE_NAMES: dict[str, tuple[str, ...]] = {
    "shoulder": ("upperarm", "arm", "humerus", "shoulder"),
    "elbow": ("forearm", "lowerarm", "elbow", "radius"),
    "wrist": ("wrist", "hand"),
    "hand": ("handmiddle1", "handindex1", "hand", "fingers", "hand_end", "wrist_end"),
    "hip": ("upleg", "upperleg", "thigh", "femur", "hip"),
    "knee": ("knee", "shin", "lowerleg", "calf", "tibia", "leg"),
    "ankle": ("ankle", "foot"),
    "foot": ("toebase", "toe", "toes", "foot", "ankle_end", "foot_end"),
}
_UNSIDED: dict[str, tuple[str, ...]] = {
    "pelvis": ("hips", "hip", "pelvis", "root"),
    "neck": ("neck", "neck1", "lowerneck", "upperneck"),
    "head": ("head_end", "headtop_end", "headtop", "head"),
}

# 2D layouts: index → canonical joint (or a helper point: nose, eyes, ears)
_BODY_25 = ("head", "neck", "right_shoulder", "right_elbow", "right_wrist", "left_shoulder", "left_elbow",
            "left_wrist", "pelvis", "right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle",
            "right_eye", "left_eye", "right_ear", "left_ear", "left_foot", "left_small_toe", "left_heel",
            "right_foot", "right_small_toe", "right_heel")
_COCO_18 = ("head", "neck", "right_shoulder", "right_elbow", "right_wrist", "left_shoulder", "left_elbow",
            "left_wrist", "right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle",
            "right_eye", "left_eye", "right_ear", "left_ear")
_COCO_17 = ("head", "left_eye", "right_eye", "left_ear", "right_ear", "left_shoulder", "right_shoulder",
            "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hip", "right_hip", "left_knee",
            "right_knee", "left_ankle", "right_ankle")
_MEDIAPIPE_33 = ("head", "left_eye_inner", "left_eye", "left_eye_outer", "right_eye_inner", "right_eye",
                 "right_eye_outer", "left_ear", "right_ear", "mouth_left", "mouth_right", "left_shoulder",
                 "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_pinky",
                 "right_pinky", "left_hand", "right_hand", "left_thumb", "right_thumb", "left_hip", "right_hip",
                 "left_knee", "right_knee", "left_ankle", "right_ankle", "left_heel", "right_heel", "left_foot",
                 "right_foot")
#: Layout name → the joint at each index (``head`` is the nose; names outside
#: :data:`CANONICAL` are read but not retargeted).
LAYOUTS: dict[str, tuple[str, ...]] = {"body_25": _BODY_25, "coco_18": _COCO_18, "coco_17": _COCO_17,
                                       "mediapipe_33": _MEDIAPIPE_33}

_FAMILY_MARKS = (("rokoko", ("thigh", "shin", "upperarm", "lowerarm")), ("asf", ("humerus", "femur", "tibia")),
                 ("mixamo", ("forearm", "upleg")), ("cmu", ("elbow", "knee")))


def split_name(name: str) -> tuple[str | None, str]:
    """``(side, base)`` of a source joint name: side ``"left"``, ``"right"`` or ``None``.

    >>> split_name("mixamorig:LeftForeArm")
    ('left', 'forearm')
    >>> split_name("Bip01 R Calf")
    ('right', 'calf')
    """
    end = name.endswith("_end")
    name = name[:-4] if end else name
    name = name.rsplit(":", 1)[-1]
    name = re.sub(r"^mixamorig\d*_", "", name, flags=re.IGNORECASE)
    tokens = [t for t in re.split(r"[\s_.\-|]+", name) if t]
    tokens = [t for t in tokens if not re.fullmatch(r"bip\d*|cc_base|def", t, flags=re.IGNORECASE)] or tokens
    side: str | None = None
    if len(tokens) > 1 and tokens[0].lower() in ("l", "r", "left", "right"):
        side, tokens = ("left" if tokens[0].lower().startswith("l") else "right"), tokens[1:]
    elif len(tokens) > 1 and tokens[-1].lower() in ("l", "r", "left", "right"):
        side, tokens = ("left" if tokens[-1].lower().startswith("l") else "right"), tokens[:-1]
    base = "".join(tokens).lower()
    if side is None:
        for word, s in (("left", "left"), ("right", "right")):
            if base.startswith(word) and len(base) > len(word):
                side, base = s, base[len(word):]
                break
            if base.endswith(word) and len(base) > len(word):
                side, base = s, base[: -len(word)]
                break
    if side is None and re.fullmatch(r"[lr](humerus|radius|wrist|hand|femur|tibia|foot|toes|clavicle|"
                                     r"fingers|thumb|shoulder|elbow|hip|knee|ankle)", base):
        side, base = ("left" if base[0] == "l" else "right"), base[1:]
    return side, base + ("_end" if end else "")


def match_names(names: list[str] | tuple[str, ...]) -> dict[str, str]:
    """Canonical joint → the source name it is read from, for the joints found.

    Parameters
    ----------
    names : sequence of str
        The source skeleton's joint names (End Sites as ``<parent>_end``).

    Returns
    -------
    dict
        E.g. ``{"left_shoulder": "mixamorig:LeftArm", "left_elbow": "mixamorig:LeftForeArm", ...}``.
    """
    found: dict[tuple[str | None, str], str] = {}
    for name in names:
        found.setdefault(split_name(name), name)
    out: dict[str, str] = {}
    for canonical, bases in _UNSIDED.items():
        for base in bases:
            if (None, base) in found:
                out[canonical] = found[(None, base)]
                break
    for side in ("left", "right"):
        used: set[str] = set()
        for joint in SIDED:
            for base in BASE_NAMES[joint]:
                if (side, base) in found and base not in used:
                    out[f"{side}_{joint}"] = found[(side, base)]
                    used.add(base)
                    break
    if out.get("pelvis") is None and names:
        out["pelvis"] = names[0]
    return out


def family_of(mapping: dict[str, str]) -> str:
    """The name family the mapping came from: ``mixamo``, ``cmu``, ``rokoko``, ``asf`` or ``other``."""
    bases = {split_name(v)[1] for v in mapping.values()}
    for family, marks in _FAMILY_MARKS:
        if bases & set(marks):
            return family
    return "other"
