"""Non-rigid target motions: fields that move every vertex of a rest mesh (benchmark targets).

Unlike :mod:`benchmarks._lib.procedural_motion` (keypoint poses, posed by ARAP), these act on any points
directly, so a target video can change shape *between* keypoints — what keypoint motion
cannot explain. Each returns ``(N, V, 2)`` for ``(V, 2)`` rest points; frames 0 and
``N − 1`` are the rest points. Used by :mod:`benchmarks.studies.temporal_study`.
"""

from __future__ import annotations

import math

import numpy as np

from benchmarks._lib.procedural_motion import REFERENCE_SIZE, clip_times


def squash_stretch(vertices: np.ndarray, frames: int, size: int, height_px: float = 24.0,
                   stretch: float = 0.12, squash: float = 0.15) -> np.ndarray:
    """A jump with stretch in the air and squash on landing, applied to every point.

    Parameters
    ----------
    vertices : np.ndarray
        ``(V, 2)`` rest points, canvas pixels (y down).
    frames : int
        ``N``.
    size : int
        Canvas size (``height_px`` refers to 256 px).
    height_px, stretch, squash : float
        Apex height, largest relative vertical stretch (airborne) and squash (landing).

    Returns
    -------
    np.ndarray
        ``(N, V, 2)``; frames 0 and ``N − 1`` are the rest points. Scales are about the
        ground point (mean x, largest y), the width by the inverse of the height (area kept).
    """
    rest = np.asarray(vertices, dtype=np.float64)
    u = clip_times(frames)
    air = np.clip((u - 0.1) / 0.6, 0.0, 1.0)
    land = np.clip((u - 0.7) / 0.25, 0.0, 1.0)
    lift = height_px * size / REFERENCE_SIZE * 4.0 * air * (1.0 - air)
    sy = 1.0 + stretch * np.sin(2.0 * math.pi * air) ** 2 - squash * np.sin(math.pi * land)
    ground = np.array([rest[:, 0].mean(), rest[:, 1].max()])
    scale = np.stack([1.0 / sy, sy], -1)[:, None, :]  # (N, 1, 2)
    out = ground + (rest[None] - ground) * scale
    out[..., 1] -= lift[:, None]
    out[[0, -1]] = rest
    return out


def breathe(vertices: np.ndarray, frames: int, centre: np.ndarray, radius: float, amount: float = 0.15,
            cycles: int = 2) -> np.ndarray:
    """A local radial swell ``v ← c + (v − c)(1 + a(u) exp(−‖v − c‖²/2r²))``.

    Parameters
    ----------
    vertices : np.ndarray
        ``(V, 2)`` rest points.
    frames : int
        ``N``.
    centre : np.ndarray
        ``(2,)`` centre ``c`` of the swell.
    radius : float
        Falloff radius ``r``, pixels.
    amount, cycles : float, int
        ``a(u) = amount · sin²(π · cycles · u)``: ``cycles`` breaths, back at rest at the end.

    Returns
    -------
    np.ndarray
        ``(N, V, 2)``; frames 0 and ``N − 1`` are the rest points.
    """
    rest = np.asarray(vertices, dtype=np.float64)
    rel = rest - np.asarray(centre, dtype=np.float64)
    weight = np.exp(-(rel**2).sum(-1) / (2.0 * radius**2))  # (V,)
    a = amount * np.sin(math.pi * cycles * clip_times(frames)) ** 2  # (N,)
    out = rest[None] + rel[None] * (a[:, None] * weight[None])[..., None]
    out[[0, -1]] = rest
    return out


def bend_between(vertices: np.ndarray, frames: int, root: np.ndarray, tip: np.ndarray, amount: float = 0.35,
                 width: float = 0.35) -> np.ndarray:
    """Bend the part between ``root`` and ``tip`` sideways; both ends stay put.

    ``v ← v + n̂ · amount·L · sin(2πu) · sin(π s) · exp(−h²/2(width·L)²)`` with ``s ∈ [0, 1]``
    the clipped position of ``v`` along ``root → tip`` (length ``L``), ``h`` its distance
    across and ``n̂`` the segment's normal. Points at ``s ≤ 0`` or ``s ≥ 1`` (the ends
    included) do not move.

    Parameters
    ----------
    vertices : np.ndarray
        ``(V, 2)`` rest points.
    frames : int
        ``N``.
    root, tip : np.ndarray
        ``(2,)`` the two fixed ends.
    amount, width : float
        Largest sideways offset and falloff across, as fractions of ``L``.

    Returns
    -------
    np.ndarray
        ``(N, V, 2)``; one bend each way over the clip, frames 0 and ``N − 1`` at rest.
    """
    rest = np.asarray(vertices, dtype=np.float64)
    root, tip = np.asarray(root, dtype=np.float64), np.asarray(tip, dtype=np.float64)
    axis = tip - root
    length = float(np.linalg.norm(axis))
    if length <= 0:
        raise ValueError("root and tip coincide")
    along, normal = axis / length, np.array([-axis[1], axis[0]]) / length
    rel = rest - root
    s = np.clip(rel @ along / length, 0.0, 1.0)
    h = rel @ normal
    weight = np.sin(math.pi * s) * np.exp(-(h**2) / (2.0 * (width * length) ** 2))  # (V,)
    swing = amount * length * np.sin(2.0 * math.pi * clip_times(frames))  # (N,)
    out = rest[None] + (swing[:, None] * weight[None])[..., None] * normal
    out[[0, -1]] = rest
    return out
