"""Key poses of a built-in motion or a motion file for a clipart: its body labels, then the motion.

:func:`motion_key_poses` reads (or infers) the rig's body labels and builds the
motion's key poses; an uncertain labelling is said in one line.
:func:`clip_motion_key_poses` retargets a motion file or bundled clip
(:mod:`flexiclip.mocap`) onto the labels, one key pose per frame.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from flexiclip.clipart.clipart import Clipart
from flexiclip.guidance.keyframes import parse_keyframes
from flexiclip.mocap.key_poses import clip_key_poses
from flexiclip.mocap.library import resolve_motion
from flexiclip.motion.presets import build_keyframes
from flexiclip.rig.body import Body
from flexiclip.rig.body_labels import body_of

__all__ = ["clip_motion_key_poses", "motion_key_poses"]

log = logging.getLogger(__name__)


def motion_key_poses(name: str, clipart: Clipart, *, frames: int, cycles: float, amplitude: float,
                     part: str | None = None, body: Body | None = None) -> tuple[np.ndarray, np.ndarray, bool]:
    """Key times, poses and looping of built-in motion ``name`` on ``clipart``'s rig.

    Parameters
    ----------
    name : str
        The motion.
    clipart : Clipart
        Its rig (keypoints ``(M, 2)``, edges) and silhouette (for the body labels).
    frames, cycles, amplitude, part
        As ``--frames``, ``--cycles``, ``--amplitude``, ``--part``.
    body : Body, optional
        The rig's labels (default: :func:`~flexiclip.rig.body_labels.body_of`).

    Returns
    -------
    times : np.ndarray
        ``(K,)`` key times in [0, 1].
    poses : np.ndarray
        ``(K, M, 2)``.
    loop : bool
    """
    if body is None:
        body = body_of(clipart.rig, mask=clipart.alpha > 0.5, size=clipart.size)
    if not body.confident:
        log.warning("the body labels are uncertain (%s); --motion %s uses them as they are",
                    body.reason, name)
    data = build_keyframes(name, clipart.rig, frames=frames, cycles=cycles, amplitude=amplitude,
                           size=clipart.size, body=body, part=part)
    return parse_keyframes(data, clipart.rig.keypoints, clipart.size, f"motion {name!r}")


def clip_motion_key_poses(spec: str, clipart: Clipart, *, frames: int, motion_range: str | None = None,
                          retarget_file: str | None = None) -> tuple[np.ndarray, np.ndarray, dict]:
    """Key times ``(N,)``, poses ``(N, M, 2)`` and the ``retarget.json`` object of the motion
    file or bundled clip ``spec`` on ``clipart``'s rig
    (:func:`~flexiclip.mocap.key_poses.clip_key_poses`)."""
    source = resolve_motion(spec)
    assert source.path is not None
    body = body_of(clipart.rig, mask=clipart.alpha > 0.5, size=clipart.size)
    if not body.confident:
        log.warning("the body labels are uncertain (%s); --motion %s uses them as they are", body.reason, spec)
    times, poses, _, doc = clip_key_poses(source.path, clipart.rig.keypoints, body, frames=frames,
                                          motion_range=motion_range,
                                          retarget_file=None if retarget_file is None else Path(retarget_file))
    return times, poses, doc
