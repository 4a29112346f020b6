"""MediaPipe Pose landmarks JSON: 33 landmarks per frame.

The layout FlexiClip reads (and writes for ``--motion VIDEO``)::

    {"format": "mediapipe-pose", "fps": 30, "width": 640, "height": 480,
     "frames": [{"landmarks": [[x, y, z, visibility], ... 33 ...]}, ...]}

* ``x``, ``y``: MediaPipe's normalised image coordinates (0..1, x right, y
  down); they are scaled by ``width`` and ``height`` (default 1 each, i.e. a
  square image) so that angles are those of the picture.
* ``z``, ``visibility``: optional; a landmark with ``visibility`` < 0.5, or a
  frame with ``"landmarks": []`` or ``null``, is missing and filled from the
  nearest frames.
* The order is MediaPipe's ``PoseLandmark`` enum (0 nose, 11/12 left/right
  shoulder, 13/14 elbows, 15/16 wrists, 23/24 hips, 25/26 knees, 27/28 ankles,
  31/32 foot index; :data:`~flexiclip.mocap.joint_names.LAYOUTS` ``mediapipe_33``).
* ``fps`` defaults to 30. A bare list of frames (each a list of 33 landmarks) is read too.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from flexiclip.errors import InputError
from flexiclip.mocap.clip import DEFAULT_FPS, PoseClip, clip_from_layout

__all__ = ["FORMAT", "MAX_FRAMES", "VISIBLE", "parse_mediapipe", "read_mediapipe"]

FORMAT = "mediapipe-pose"
MAX_FRAMES = 100_000
#: Landmarks less visible than this are missing.
VISIBLE = 0.5


def _number(doc: dict, key: str, default: float, source: str) -> float:
    value = doc.get(key, default)
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not (math.isfinite(value) and value > 0):
        raise InputError(f"{source}: {key!r} must be a positive number")
    return float(value)


def parse_mediapipe(doc: object, source: str) -> PoseClip:
    """The 2D :class:`~flexiclip.mocap.clip.PoseClip` of a parsed landmarks document (module docstring).

    Raises
    ------
    InputError
        Not the layout above, a frame with other than 33 landmarks, a landmark
        that is not 2 to 4 finite numbers, no frames, too many, or no shoulders and hips.
    """
    if isinstance(doc, list):
        doc = {"frames": [{"landmarks": f} for f in doc]}
    if not isinstance(doc, dict) or not isinstance(doc.get("frames"), list):
        raise InputError(f"{source}: a MediaPipe landmarks file has a 'frames' list (see docs/contracts.md)")
    frames = doc["frames"]
    if not frames:
        raise InputError(f"{source}: the clip has no frames")
    if len(frames) > MAX_FRAMES:
        raise InputError(f"{source}: {len(frames)} frames; at most {MAX_FRAMES} are read")
    fps = _number(doc, "fps", DEFAULT_FPS, source)
    scale = np.array([_number(doc, "width", 1.0, source), _number(doc, "height", 1.0, source)])
    points = np.full((len(frames), 33, 2), np.nan)
    for f, frame in enumerate(frames):
        marks = frame.get("landmarks") if isinstance(frame, dict) else frame
        if not marks:
            continue
        if not isinstance(marks, list) or len(marks) != 33:
            raise InputError(f"{source}: frame {f}: 33 landmarks expected")
        for k, mark in enumerate(marks):
            if (not isinstance(mark, list) or not 2 <= len(mark) <= 4
                    or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in mark)):
                raise InputError(f"{source}: frame {f}, landmark {k}: 2 to 4 finite numbers expected")
            if len(mark) < 4 or mark[3] >= VISIBLE:
                points[f, k] = np.asarray(mark[:2], dtype=np.float64) * scale
    return clip_from_layout(points, "mediapipe_33", fps, "mediapipe")


def read_mediapipe(path: Path) -> PoseClip:
    """Read a MediaPipe landmarks JSON file (see :func:`parse_mediapipe`)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError) as exc:  # nested too deep for the parser: refused too
        raise InputError(f"{path}: not readable JSON ({exc})") from None
    return parse_mediapipe(doc, str(path))
