"""Read any motion file into a :class:`~flexiclip.mocap.clip.PoseClip`, by its kind.

* ``*.bvh``: BVH mocap (:mod:`flexiclip.mocap.bvh`);
* a folder: OpenPose ``--write_json`` output (:mod:`flexiclip.mocap.openpose`);
* ``*.json``: a MediaPipe landmarks document (an object with ``"frames"``, or a
  list of 33-landmark lists) or COCO keypoint results (a list of objects with
  ``"keypoints"``), told apart by their content.
"""

from __future__ import annotations

import json
from pathlib import Path

from flexiclip.errors import InputError
from flexiclip.mocap.bvh import read_bvh
from flexiclip.mocap.clip import PoseClip, clip_from_bvh
from flexiclip.mocap.coco import parse_coco
from flexiclip.mocap.mediapipe import parse_mediapipe
from flexiclip.mocap.openpose import read_openpose

__all__ = ["MOTION_SUFFIXES", "load_clip"]

MOTION_SUFFIXES = (".bvh", ".json")
#: The largest JSON motion file read (bytes).
MAX_JSON_BYTES = 200_000_000


def load_clip(path: Path, joints: dict[str, str] | None = None) -> PoseClip:
    """The pose clip in ``path``.

    Parameters
    ----------
    path : Path
        A BVH file, an OpenPose JSON folder, or a COCO / MediaPipe JSON file.
    joints : dict, optional
        Canonical joint → BVH joint name, overriding the automatic name match.

    Raises
    ------
    InputError
        Missing or malformed file, or a kind FlexiClip does not read.
    """
    if path.is_dir():
        return read_openpose(path)
    if not path.is_file():
        raise InputError(f"motion file {path} does not exist")
    suffix = path.suffix.lower()
    if suffix == ".bvh":
        bvh = read_bvh(path)
        return clip_from_bvh(bvh.names, bvh.positions(), 1.0 / bvh.frame_time, joints)
    if suffix != ".json":
        raise InputError(f"{path}: not a motion file FlexiClip reads (.bvh, an OpenPose folder, COCO or "
                         "MediaPipe .json)")
    if path.stat().st_size > MAX_JSON_BYTES:
        raise InputError(f"{path}: larger than {MAX_JSON_BYTES // 1_000_000} MB")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError) as exc:  # nested too deep for the parser: refused too
        raise InputError(f"{path}: not readable JSON ({exc})") from None
    if isinstance(doc, dict) or (isinstance(doc, list) and doc and isinstance(doc[0], list)):
        return parse_mediapipe(doc, str(path))
    return parse_coco(doc, str(path))
