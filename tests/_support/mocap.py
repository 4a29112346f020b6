"""Motion files for the tests: generated BVH clips and 2D pose files made from their frontal projection."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from flexiclip.mocap.clip import PoseClip
from flexiclip.mocap.joint_names import LAYOUTS
from flexiclip.mocap.load import load_clip
from flexiclip.mocap.synth import bvh_text


def arm_swing_poses(frames: int, degrees: float = 60.0, start: float = -70.0) -> list[dict]:
    """The left upper arm turns about the forward axis from ``start`` by ``degrees`` (frontal plane),
    the right forearm and left leg a little; the hips bob."""
    out = []
    for i in range(frames):
        u = i / (frames - 1)
        out.append({"l_arm": (0.0, 0.0, start + degrees * u), "r_forearm": (0.0, 0.0, 30.0 * math.sin(math.pi * u)),
                    "r_arm": (0.0, 0.0, 70.0), "l_upleg": (0.0, 0.0, 15.0 * u), "root": (0.0, -4.0 * u, 0.0)})
    return out


def write_bvh(path: Path, poses: list[dict], **kw) -> Path:
    path.write_text(bvh_text(poses, **kw), encoding="utf-8")
    return path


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


def bvh_clip(path: Path) -> PoseClip:
    return load_clip(path)
