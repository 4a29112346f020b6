"""2D pose files made from a 3D clip's frontal projection (OpenPose, COCO, MediaPipe), for benchmarks and tests."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from flexiclip.mocap.clip import PoseClip
from flexiclip.mocap.joint_names import LAYOUTS


def frontal_points(clip: PoseClip, layout: str, scale: float = 2.0, centre: tuple[float, float] = (320, 400)
                   ) -> np.ndarray:
    """``(F, K, 2)`` image points of a 3D clip seen from the front (x = X, y = −Y), NaN where the layout
    has a joint the clip lacks."""
    names = LAYOUTS[layout]
    pts = np.full((clip.frames, len(names), 2), np.nan)
    for k, name in enumerate(names):
        v = clip.joints.get(name)
        if v is not None:
            pts[:, k, 0] = centre[0] + scale * v[:, 0]
            pts[:, k, 1] = centre[1] - scale * v[:, 1]
    return pts


def write_openpose(folder: Path, pts: np.ndarray) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for f, frame in enumerate(pts):
        values = []
        for x, y in frame:
            values += [0.0, 0.0, 0.0] if not np.isfinite(x) else [float(x), float(y), 0.9]
        doc = {"version": 1.3, "people": [{"person_id": [-1], "pose_keypoints_2d": values}]}
        (folder / f"clip_{f:012d}_keypoints.json").write_text(json.dumps(doc), encoding="utf-8")
    return folder


def write_coco(path: Path, pts: np.ndarray) -> Path:
    dets = []
    for f, frame in enumerate(pts):
        values = []
        for x, y in frame:
            values += [0.0, 0.0, 0] if not np.isfinite(x) else [float(x), float(y), 2]
        dets.append({"image_id": f, "category_id": 1, "keypoints": values, "score": 0.9})
    path.write_text(json.dumps(dets), encoding="utf-8")
    return path


def write_mediapipe(path: Path, pts: np.ndarray, width: float, height: float) -> Path:
    frames = []
    for frame in pts:
        marks = [[0.0, 0.0, 0.0, 0.0] if not np.isfinite(x) else [float(x) / width, float(y) / height, 0.0, 0.99]
                 for x, y in frame]
        frames.append({"landmarks": marks})
    doc = {"format": "mediapipe-pose", "fps": 30, "width": width, "height": height, "frames": frames}
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path
