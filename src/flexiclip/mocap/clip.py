"""A pose clip: canonical joints over time, from any mocap or pose file.

:class:`PoseClip` is what every reader returns and retargeting reads: per
canonical joint (:data:`~flexiclip.mocap.joint_names.CANONICAL`) its positions
over the clip's frames, either 3D world positions (BVH: y up by convention,
see :mod:`flexiclip.mocap.planes`) or 2D image positions (x right, y down, as
a camera facing the person sees them: the character's left on the viewer's
right). Missing 2D points (confidence 0) are filled from the nearest frames.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flexiclip.errors import InputError
from flexiclip.mocap.joint_names import CANONICAL, LAYOUTS, family_of, match_names

__all__ = ["DEFAULT_FPS", "PoseClip", "clip_from_bvh", "clip_from_layout", "fill_gaps", "sample_clip"]

#: Frame rate of pose files that carry none (OpenPose, COCO, MediaPipe without ``fps``).
DEFAULT_FPS = 30.0


@dataclass(frozen=True)
class PoseClip:
    """Canonical joints over time.

    Attributes
    ----------
    joints : dict[str, np.ndarray]
        Canonical name → ``(F, D)`` positions, ``D = 3`` (world) or ``2`` (image px).
    fps : float
        Frames per second.
    source : str
        ``"bvh"``, ``"openpose"``, ``"coco"`` or ``"mediapipe"``.
    family : str
        The joint-name family (``mixamo``, ``cmu``, ``rokoko``, ``asf``) or 2D layout.
    names : dict[str, str]
        Canonical name → the source joint it was read from (name or ``#index``).
    """

    joints: dict[str, np.ndarray]
    fps: float
    source: str
    family: str
    names: dict[str, str] = field(default_factory=dict)

    @property
    def frames(self) -> int:
        """Number of frames ``F``."""
        return int(next(iter(self.joints.values())).shape[0])

    @property
    def dims(self) -> int:
        """``3`` for world positions, ``2`` for image positions."""
        return int(next(iter(self.joints.values())).shape[1])

    @property
    def duration(self) -> float:
        """Seconds from the first frame to the last, ``(F − 1) / fps``."""
        return (self.frames - 1) / self.fps


def _with_midpoints(joints: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``pelvis`` and ``neck`` as the midpoints of the hips and of the shoulders, where both are known."""
    out = dict(joints)
    for mid, side in (("pelvis", "hip"), ("neck", "shoulder")):
        a, b = joints.get(f"left_{side}"), joints.get(f"right_{side}")
        if a is not None and b is not None:
            out[mid] = (a + b) / 2.0
    return out


def clip_from_bvh(names: tuple[str, ...], positions: np.ndarray, fps: float,
                  mapping: dict[str, str] | None = None) -> PoseClip:
    """A :class:`PoseClip` from BVH forward kinematics.

    Parameters
    ----------
    names : tuple[str, ...]
        ``J`` joint names (End Sites ``<parent>_end``).
    positions : np.ndarray
        ``(F, J, 3)`` world positions.
    fps : float
    mapping : dict, optional
        Canonical joint → source name, overriding the automatic match
        (:func:`~flexiclip.mocap.joint_names.match_names`).
    """
    auto = match_names(list(names))
    chosen = {**auto, **(mapping or {})}
    index = {n: k for k, n in enumerate(names)}
    unknown = sorted(v for v in chosen.values() if v not in index)
    if unknown:
        raise InputError(f"the retarget file names joints the clip does not have: {', '.join(unknown)}")
    joints = {c: positions[:, index[n]].astype(np.float64) for c, n in chosen.items() if c in CANONICAL}
    return PoseClip(_with_midpoints(joints), fps, "bvh", family_of(auto), {c: chosen[c] for c in joints})


def fill_gaps(values: np.ndarray) -> np.ndarray | None:
    """``(F, D)`` with NaN rows filled linearly from the known frames (held at the ends);
    ``None`` when no frame is known."""
    known = np.isfinite(values).all(axis=1)
    if not known.any():
        return None
    f = np.arange(values.shape[0])
    return np.stack([np.interp(f, f[known], values[known, d]) for d in range(values.shape[1])], axis=1)


def clip_from_layout(points: np.ndarray, layout: str, fps: float, source: str) -> PoseClip:
    """A 2D :class:`PoseClip` from ``(F, K, 2)`` image points in a layout of :data:`LAYOUTS`
    (NaN where a point is missing).

    Raises
    ------
    InputError
        The shoulders and hips are never seen.
    """
    names = LAYOUTS[layout]
    joints: dict[str, np.ndarray] = {}
    for k, name in enumerate(names[: points.shape[1]]):
        if name in CANONICAL:
            filled = fill_gaps(points[:, k])
            if filled is not None:
                joints[name] = filled
    if not all(f"{s}_{j}" in joints for s in ("left", "right") for j in ("shoulder", "hip")):
        raise InputError(f"{source}: the shoulders and hips are never seen; nothing to retarget")
    joints = _with_midpoints(joints)
    names_used = {c: f"#{names.index(c)}" for c in joints if c in names}
    return PoseClip(joints, fps, source, layout, names_used)


def sample_clip(clip: PoseClip, frames: int, start: float | None = None, end: float | None = None) -> PoseClip:
    """The clip resampled onto ``frames`` frames: frame ``i`` shows time
    ``start + (end − start) · i / (frames − 1)`` seconds (linear between clip frames).

    Parameters
    ----------
    clip : PoseClip
    frames : int
        ``N ≥ 2``.
    start, end : float, optional
        Seconds (``--motion-range``); default the whole clip.

    Raises
    ------
    InputError
        A range outside the clip or empty.
    """
    lo = 0.0 if start is None else float(start)
    hi = clip.duration if end is None else float(end)
    if not (0.0 <= lo < hi <= clip.duration + 1e-9) and not (clip.frames == 1 and lo == hi == 0.0):
        raise InputError(f"--motion-range {lo:g}:{hi:g} is outside the clip (0:{clip.duration:g} seconds) or empty")
    at = (lo + (hi - lo) * np.arange(frames) / (frames - 1)) * clip.fps
    src = np.arange(clip.frames, dtype=np.float64)
    out = {name: np.stack([np.interp(at, src, v[:, d]) for d in range(v.shape[1])], axis=1)
           for name, v in clip.joints.items()}
    return PoseClip(out, clip.fps, clip.source, clip.family, dict(clip.names))
