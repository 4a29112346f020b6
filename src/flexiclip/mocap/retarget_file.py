"""The retarget file: ``retarget.json`` written to the run folder, and overrides read back (YAML or JSON).

Written (everything chosen automatically, for editing)::

    {"format": "flexiclip-retarget", "version": 1,
     "clip": {"source": "bvh", "family": "mixamo", "frames": 60, "fps": 30.0},
     "joints": {"left_shoulder": "mixamorig:LeftArm", ...},
     "planes": {"left arm": "auto", ...},
     "bones": [{"part": "left arm", "rig": [1, 3], "clip": ["left_shoulder", "left_elbow"],
                "plane": "frontal"}, ...],
     "root_scale": 1.84, "directions": "absolute"}

Read (``--retarget FILE``), every key optional:

* ``joints``: canonical joint → the BVH joint name to read it from (merged
  over the automatic match);
* ``planes``: part name (``"left arm"``) → ``auto``, ``frontal``, ``pca`` or ``sagittal``;
* ``bones``: entries matched to the automatic ones by ``rig`` (a keypoint
  index, or a list of indices for a pivot between keypoints); each may set
  ``clip`` (two canonical joints, or ``null`` to leave that bone unmapped) and ``plane``;
* ``root_scale``: drawing px per clip unit for the root's motion (0: the root stays);
* ``directions``: ``absolute`` (default: bones point as the clip's) or ``relative``
  (bones turn as the clip's from the drawn pose; :mod:`flexiclip.mocap.retarget`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from flexiclip.errors import InputError
from flexiclip.mocap.clip import PoseClip
from flexiclip.mocap.joint_names import CANONICAL
from flexiclip.mocap.planes import PLANES
from flexiclip.mocap.retarget import DEFAULT_DIRECTIONS, Retarget

__all__ = ["FORMAT", "read_retarget", "retarget_json"]

FORMAT = "flexiclip-retarget"
_KEYS = {"format", "version", "clip", "joints", "planes", "bones", "root_scale", "directions"}
DIRECTIONS = ("absolute", "relative")


def _bone(entry: object, where: str) -> dict[str, Any]:
    if not isinstance(entry, dict) or "rig" not in entry:
        raise InputError(f"{where}: each bone is an object with 'rig'")
    rig = entry["rig"]
    if not (isinstance(rig, list) and len(rig) == 2 and all(
            isinstance(r, int) or (isinstance(r, list) and all(isinstance(x, int) for x in r)) for r in rig)):
        raise InputError(f"{where}: 'rig' is two keypoints (an index, or a list of indices for a pivot)")
    clip = entry.get("clip")
    if clip is not None and not (isinstance(clip, list) and len(clip) == 2 and all(c in CANONICAL for c in clip)):
        raise InputError(f"{where}: 'clip' is two of {', '.join(CANONICAL)}, or null")
    plane = entry.get("plane", "auto")
    if plane not in PLANES:
        raise InputError(f"{where}: 'plane' is one of {', '.join(PLANES)}")
    return {"rig": rig, "clip": clip, "plane": plane}


def _parse(text: str, path: Path) -> object:
    if path.suffix.lower() in (".yaml", ".yml"):
        import yaml

        try:
            return yaml.safe_load(text)
        except (yaml.YAMLError, RecursionError) as exc:
            raise InputError(f"retarget file {path}: not readable YAML ({exc})") from None
    try:
        return json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise InputError(f"retarget file {path}: not readable JSON ({exc})") from None


def read_retarget(path: Path) -> dict[str, Any]:
    """Overrides from a retarget file (module docstring); YAML for ``.yaml`` / ``.yml``, else JSON.

    Raises
    ------
    InputError
        Unreadable, or a key or value outside the layout above.
    """
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read retarget file {path}: {exc.strerror or exc}") from None
    doc = _parse(text, path)
    where = f"retarget file {path}"
    if not isinstance(doc, dict) or set(doc) - _KEYS:
        raise InputError(f"{where}: an object with some of {', '.join(sorted(_KEYS))}")
    joints = doc.get("joints", {})
    if not isinstance(joints, dict) or not all(k in CANONICAL and isinstance(v, str) for k, v in joints.items()):
        raise InputError(f"{where}: 'joints' maps canonical joints ({', '.join(CANONICAL)}) to clip joint names")
    planes = doc.get("planes", {})
    if not isinstance(planes, dict) or not all(isinstance(k, str) and v in PLANES for k, v in planes.items()):
        raise InputError(f"{where}: 'planes' maps part names to one of {', '.join(PLANES)}")
    bones = doc.get("bones", [])
    if not isinstance(bones, list):
        raise InputError(f"{where}: 'bones' is a list")
    out: dict[str, Any] = {"joints": joints, "planes": planes, "bones": [_bone(b, where) for b in bones]}
    directions = doc.get("directions", DEFAULT_DIRECTIONS)
    if directions not in DIRECTIONS:
        raise InputError(f"{where}: 'directions' is absolute or relative")
    out["directions"] = directions
    scale = doc.get("root_scale")
    if scale is not None:
        if not isinstance(scale, (int, float)) or not (math.isfinite(scale) and scale >= 0):
            raise InputError(f"{where}: 'root_scale' is a number >= 0")
        out["root_scale"] = float(scale)
    return out


def retarget_json(clip: PoseClip, result: Retarget, planes: dict[str, str],
                  directions: str = DEFAULT_DIRECTIONS) -> dict[str, Any]:
    """The ``retarget.json`` object of a retargeted clip (module docstring)."""
    return {
        "format": FORMAT, "version": 1,
        "clip": {"source": clip.source, "family": clip.family, "frames": clip.frames, "fps": clip.fps},
        "joints": dict(clip.names),
        "planes": {s.part: planes.get(s.part, "auto") for s in result.segments},
        "bones": [{"part": s.part, "rig": [list(r) if isinstance(r, tuple) else r for r in s.rig],
                   "clip": list(s.clip), "plane": s.plane} for s in result.segments],
        "root_scale": result.root_scale, "directions": directions,
    }
