"""OpenPose ``--write_json`` folders: one ``*_keypoints.json`` per frame, BODY_25 or COCO-18.

Each file holds ``{"people": [{"pose_keypoints_2d": [x0, y0, c0, x1, ...]}, ...]}``
in image pixels (x right, y down). The layout follows from the value count (75:
BODY_25, 54: COCO-18); frames are the files in name order. Per frame the person
with the highest summed confidence is read; a point with confidence 0 (or a
frame with nobody) is missing and filled from the nearest frames.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from flexiclip.errors import InputError
from flexiclip.mocap.clip import DEFAULT_FPS, PoseClip, clip_from_layout

__all__ = ["MAX_FILES", "read_openpose"]

#: The most frame files read from one folder.
MAX_FILES = 100_000
_LAYOUT = {75: "body_25", 54: "coco_18"}


def _person(doc: object, where: str) -> list[float] | None:
    if not isinstance(doc, dict) or not isinstance(doc.get("people"), list):
        raise InputError(f"{where}: not an OpenPose keypoints file (no 'people' list)")
    best: list[float] | None = None
    score = -1.0
    for person in doc["people"]:
        values = person.get("pose_keypoints_2d") if isinstance(person, dict) else None
        if not isinstance(values, list) or len(values) not in _LAYOUT:
            raise InputError(f"{where}: 'pose_keypoints_2d' must hold 75 (BODY_25) or 54 (COCO-18) values")
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
            raise InputError(f"{where}: a keypoint value is not a finite number")
        s = float(sum(values[2::3]))
        if s > score:
            best, score = [float(v) for v in values], s
    return best


def read_openpose(folder: Path, fps: float = DEFAULT_FPS) -> PoseClip:
    """The 2D :class:`~flexiclip.mocap.clip.PoseClip` of an OpenPose JSON folder.

    Raises
    ------
    InputError
        No keypoint files, too many, unreadable JSON, wrong value counts, mixed
        layouts, non-finite values, or no shoulders and hips.
    """
    files = sorted(p for p in folder.glob("*.json") if p.is_file())
    if not files:
        raise InputError(f"{folder}: no OpenPose *_keypoints.json files")
    if len(files) > MAX_FILES:
        raise InputError(f"{folder}: {len(files)} frame files; at most {MAX_FILES} are read")
    people: list[list[float] | None] = []
    for path in files:
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError) as exc:  # nested too deep for the parser: refused too
            raise InputError(f"{path}: not readable JSON ({exc})") from None
        people.append(_person(doc, str(path)))
    counts = {len(p) for p in people if p is not None}
    if len(counts) > 1:
        raise InputError(f"{folder}: frames mix BODY_25 and COCO-18 keypoints")
    if not counts:
        raise InputError(f"{folder}: nobody is seen in any frame")
    width = counts.pop()
    points = np.full((len(files), width // 3, 2), np.nan)
    for f, values in enumerate(people):
        if values is not None:
            v = np.asarray(values).reshape(-1, 3)
            seen = v[:, 2] > 0
            points[f, seen] = v[seen, :2]
    return clip_from_layout(points, _LAYOUT[width], fps, "openpose")
