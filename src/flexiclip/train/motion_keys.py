"""Key poses of a built-in motion for a clipart, and the one line that reports a wrecked figure.

:func:`motion_key_poses` reads (or infers) the rig's body labels and builds the
motion's key poses; an uncertain labelling is said in one line. After a run,
:func:`describe_wreck` turns the shape checks of its meshes
(:func:`~flexiclip.metrics.shape_integrity.shape_integrity`: folded or flipped
faces, faces stretched past 2×, a third of the figure thrown far from its rigid
motion) into that line, naming the frames.
"""

from __future__ import annotations

import logging

import numpy as np

from flexiclip.clipart.clipart import Clipart
from flexiclip.guidance.keyframes import parse_keyframes
from flexiclip.metrics.shape_integrity import ShapeIntegrity
from flexiclip.motion.presets import build_keyframes
from flexiclip.rig.body import Body
from flexiclip.rig.body_labels import body_of

__all__ = ["motion_key_poses", "describe_wreck"]

log = logging.getLogger(__name__)


def describe_wreck(report: ShapeIntegrity) -> str:
    """``"faces fold at frames 3-5; faces stretch past 2x at frame 4"``: what breaks where."""
    what = {"flipped": "faces fold or flip", "stretch": "faces stretch past 2x",
            "far_area": "a third of the figure is thrown far from its rigid motion"}
    parts = []
    for key, frames in report.violations.items():
        if frames:
            spans = _spans(frames)
            parts.append(f"{what[key]} at frame{'s' if len(frames) > 1 else ''} {spans}")
    return "; ".join(parts)


def _spans(frames: list[int]) -> str:
    out: list[str] = []
    start = prev = frames[0]
    for f in frames[1:] + [None]:  # type: ignore[list-item]
        if f is not None and f == prev + 1:
            prev = f
            continue
        out.append(str(start) if start == prev else f"{start}-{prev}")
        if f is not None:
            start = prev = f
    return ", ".join(out)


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
        log.warning("flexiclip: the body labels are uncertain (%s); --motion %s uses them as they are",
                    body.reason, name)
    data = build_keyframes(name, clipart.rig, frames=frames, cycles=cycles, amplitude=amplitude,
                           size=clipart.size, body=body, part=part)
    return parse_keyframes(data, clipart.rig.keypoints, clipart.size, f"motion {name!r}")
