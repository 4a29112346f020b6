"""A motion file as key poses: read, pick the range, resample onto the run's frames, retarget.

:func:`clip_key_poses` is what ``flexiclip animate --motion FILE`` runs: every
frame of the run becomes a key pose (frame ``i`` shows clip time
``start + (end − start) · i / (N − 1)``), so keyframes guidance follows the clip
frame by frame, and ``retarget.json`` records the mapping.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from flexiclip.errors import InputError
from flexiclip.mocap.clip import PoseClip, sample_clip
from flexiclip.mocap.load import load_clip
from flexiclip.mocap.retarget import DEFAULT_DIRECTIONS, retarget
from flexiclip.mocap.retarget_file import read_retarget, retarget_json
from flexiclip.rig.body import Body

__all__ = ["clip_key_poses", "parse_range"]


def parse_range(text: str | None) -> tuple[float | None, float | None]:
    """``"START:END"`` seconds (either may be empty) → ``(start, end)``; ``None`` → ``(None, None)``.

    Raises
    ------
    InputError
        Not two numbers around a colon, negative, or ``END <= START``.
    """
    if text is None:
        return None, None
    head, sep, tail = str(text).partition(":")
    try:
        start = float(head) if head.strip() else None
        end = float(tail) if tail.strip() else None
    except ValueError:
        start = end = math.nan
    bad = not sep or any(v is not None and not (math.isfinite(v) and v >= 0) for v in (start, end))
    if bad or (start is not None and end is not None and end <= start):
        raise InputError(f"--motion-range {text!r}: give START:END in seconds, 0 <= START < END (e.g. 0.5:2)")
    return start, end


def clip_key_poses(path: Path, rest: np.ndarray, body: Body, *, frames: int, motion_range: str | None = None,
                   retarget_file: Path | None = None) -> tuple[np.ndarray, np.ndarray, PoseClip, dict[str, Any]]:
    """Key poses of the motion file ``path`` on a rig.

    Parameters
    ----------
    path : Path
        BVH, OpenPose folder, COCO or MediaPipe JSON.
    rest : np.ndarray
        ``(M, 2)`` the rig's keypoints, canvas px.
    body : Body
        The rig's labels.
    frames : int
        ``N`` frames of the run.
    motion_range : str, optional
        ``--motion-range START:END`` seconds.
    retarget_file : Path, optional
        Overrides (``--retarget``).

    Returns
    -------
    times : np.ndarray
        ``(N,)`` ``i / (N − 1)``.
    poses : np.ndarray
        ``(N, M, 2)``.
    clip : PoseClip
        The clip as sampled onto the frames.
    doc : dict
        The ``retarget.json`` object.

    Raises
    ------
    InputError
        A malformed file, a bad range, or a clip that maps onto no part of the rig.
    """
    overrides = read_retarget(retarget_file) if retarget_file is not None else {}
    start, end = parse_range(motion_range)
    source = load_clip(path, overrides.get("joints"))
    clip = sample_clip(source, frames, start, end)
    result = retarget(clip, rest, body, overrides)
    if not result.segments:
        raise InputError(f"--motion {path}: none of the clip's joints ({', '.join(sorted(clip.joints))}) maps onto "
                         f"this rig's parts ({', '.join(p.name for p in body.parts) or 'none'}); label the rig "
                         "(rig.json) or map the bones with --retarget FILE")
    poses = result.poses
    if not np.isfinite(poses).all():
        raise InputError(f"--motion {path}: the retargeted poses are not finite")
    times = np.arange(frames, dtype=np.float64) / (frames - 1)
    return times, poses, clip, retarget_json(source, result, overrides.get("planes", {}),
                                                    overrides.get("directions", DEFAULT_DIRECTIONS))
