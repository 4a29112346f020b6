"""Motion files for the tests: generated BVH clips and 2D pose files made from their frontal projection."""

from __future__ import annotations

import math
from pathlib import Path

from benchmarks._lib.pose_files import frontal_points, write_coco, write_mediapipe, write_openpose
from flexiclip.mocap.clip import PoseClip
from flexiclip.mocap.load import load_clip
from flexiclip.mocap.synth import bvh_text

__all__ = ["arm_swing_poses", "bvh_clip", "frontal_points", "write_bvh", "write_coco", "write_mediapipe",
           "write_openpose"]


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


def bvh_clip(path: Path) -> PoseClip:
    return load_clip(path)
