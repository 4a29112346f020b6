"""COCO keypoint results JSON: a list of ``{"image_id", "keypoints": [51 values], "score"}``.

``image_id`` is the frame index (an integer); ``keypoints`` are 17 ``x, y, v``
triples in the COCO-17 order, image pixels (x right, y down). Per frame the
detection with the highest ``score`` (else the first) is read; frames without
one and points with ``v == 0`` are missing and filled from the nearest frames.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from flexiclip.errors import InputError
from flexiclip.mocap.clip import DEFAULT_FPS, PoseClip, clip_from_layout

__all__ = ["MAX_FRAMES", "parse_coco", "read_coco"]

#: The largest frame index read.
MAX_FRAMES = 100_000


def parse_coco(doc: object, source: str, fps: float = DEFAULT_FPS) -> PoseClip:
    """The 2D :class:`~flexiclip.mocap.clip.PoseClip` of parsed COCO results ``doc``.

    Raises
    ------
    InputError
        Not a list of detections, a bad ``image_id``, not 51 finite keypoint values,
        no detections, too many frames, or no shoulders and hips.
    """
    if not isinstance(doc, list) or not doc:
        raise InputError(f"{source}: a COCO keypoint results file is a non-empty list of detections")
    best: dict[int, tuple[float, list[float]]] = {}
    for k, det in enumerate(doc):
        if not isinstance(det, dict):
            raise InputError(f"{source}: detection {k} is not an object")
        frame, values, score = det.get("image_id"), det.get("keypoints"), det.get("score", 0.0)
        if not isinstance(frame, int) or isinstance(frame, bool) or not 0 <= frame < MAX_FRAMES:
            raise InputError(f"{source}: detection {k}: 'image_id' must be a frame index in 0..{MAX_FRAMES - 1}")
        if not isinstance(values, list) or len(values) != 51:
            raise InputError(f"{source}: detection {k}: 'keypoints' must hold 51 values (17 x, y, v)")
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
            raise InputError(f"{source}: detection {k}: a keypoint value is not a finite number")
        s = float(score) if isinstance(score, (int, float)) and math.isfinite(score) else 0.0
        if frame not in best or s > best[frame][0]:
            best[frame] = (s, [float(v) for v in values])
    first, last = min(best), max(best)
    points = np.full((last - first + 1, 17, 2), np.nan)
    for frame, (_, values) in best.items():
        v = np.asarray(values).reshape(17, 3)
        seen = v[:, 2] > 0
        points[frame - first, seen] = v[seen, :2]
    return clip_from_layout(points, "coco_17", fps, "coco")


def read_coco(path: Path, fps: float = DEFAULT_FPS) -> PoseClip:
    """Read a COCO keypoint results JSON file (see :func:`parse_coco`)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError) as exc:  # nested too deep for the parser: refused too
        raise InputError(f"{path}: not readable JSON ({exc})") from None
    return parse_coco(doc, str(path), fps)
