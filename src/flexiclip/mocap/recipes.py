"""Recipes of the bundled clips: procedural poses written as BVH by :mod:`flexiclip.mocap.synth`.

``python -m flexiclip.mocap.recipes`` rewrites ``flexiclip/mocap/clips/*.bvh``
(60 frames at 30 fps each). The skeleton faces +z, its left is +x
(:mod:`flexiclip.mocap.synth`): ``rz`` turns an arm or leg in the frontal
plane; the punch's arms move in the sagittal plane (forward), so their frontal
projection degenerates and retargeting lays them on their PCA plane.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

from flexiclip.mocap.synth import Pose, bvh_text

__all__ = ["RECIPES", "write_clips"]

FRAMES = 60


def _bump(u: float) -> float:
    """0 → 1 → 0 smoothly over ``u`` in [0, 1] (0 outside)."""
    return math.sin(math.pi * u) ** 2 if 0.0 <= u <= 1.0 else 0.0


def _ease(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return u * u * (3 - 2 * u)


def jumping_jack(t: float) -> Pose:
    """Two jumping jacks: arms from the sides to overhead, legs apart, a hop at each."""
    s = (1 - math.cos(2 * math.pi * 2 * t)) / 2
    return {"l_arm": (0.0, 0.0, -75 + 150 * s), "r_arm": (0.0, 0.0, 75 - 150 * s),
            "l_forearm": (0.0, 0.0, 10 * s), "r_forearm": (0.0, 0.0, -10 * s),
            "l_upleg": (0.0, 0.0, 16 * s), "r_upleg": (0.0, 0.0, -16 * s),
            "l_leg": (0.0, 0.0, -4 * s), "r_leg": (0.0, 0.0, 4 * s),
            "root": (0.0, 6 * math.sin(math.pi * 4 * t) ** 2, 0.0)}


def wave_hello(t: float) -> Pose:
    """The right hand rises above the shoulder, waves three times, and comes down."""
    up = _ease(t / 0.2) * (1 - _ease((t - 0.85) / 0.15))
    wave = math.sin(2 * math.pi * 3 * (t - 0.2) / 0.65) if 0.2 <= t <= 0.85 else 0.0
    return {"r_arm": (0.0, 0.0, 80 - 110 * up), "r_forearm": (0.0, 0.0, -up * (70 + 30 * wave)),
            "l_arm": (0.0, 0.0, -78.0), "l_forearm": (0.0, 0.0, 5.0), "neck": (0.0, 0.0, -6 * up)}


def punch(t: float) -> Pose:
    """A boxer's guard, then a left, a right and a left punch straight forward."""
    left = _bump((t - 0.05) / 0.3) + _bump((t - 0.68) / 0.3)
    right = _bump((t - 0.37) / 0.3)
    pose: dict[str, tuple[float, float, float]] = {}
    for side, s, sign in (("l", left, -1.0), ("r", right, 1.0)):
        pose[f"{side}_arm"] = (60 * (1 - s), sign * 90.0, 0.0)  # forward-down (guard) to forward (punch)
        pose[f"{side}_forearm"] = (0.0, 0.0, -sign * 130 * (1 - s))  # bent up to the face, then straight
    pose["spine"] = (4 * (left + right), 0.0, 0.0)  # a lean into each punch
    pose["l_upleg"], pose["r_upleg"] = (0.0, 0.0, 6.0), (0.0, 0.0, -6.0)
    return pose


RECIPES: dict[str, Callable[[float], Pose]] = {"punch": punch, "jumping_jack": jumping_jack,
                                               "wave_hello": wave_hello}


def clip_text(name: str) -> str:
    """The BVH text of bundled clip ``name`` (Mixamo-like names, ZXY channels, 30 fps)."""
    recipe = RECIPES[name]
    return bvh_text([recipe(i / (FRAMES - 1)) for i in range(FRAMES)], family="mixamo", order="ZXY", fps=30.0)


def write_clips(folder: Path) -> list[Path]:
    """Write every recipe as ``<name>.bvh`` into ``folder``; returns the paths."""
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for name in RECIPES:
        path = folder / f"{name}.bvh"
        path.write_text(clip_text(name), encoding="utf-8")
        out.append(path)
    return out


if __name__ == "__main__":  # pragma: no cover
    from flexiclip.mocap.library import CLIPS_DIR

    for written in write_clips(CLIPS_DIR):
        print(written)
