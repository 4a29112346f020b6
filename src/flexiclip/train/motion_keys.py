"""Key poses of a built-in motion, checked on the mesh before any training.

The motion's in-betweens deform the rest mesh with the ARAP deformer (what the
keyframes prior's target video shows); :func:`~flexiclip.metrics.shape_integrity.shape_integrity`
then looks for folded or flipped faces, faces stretched past 2× and a third of the
figure thrown far from its rigid motion. A motion that would wreck the figure
first lowers its amplitude; if even the lowest keeps a wreck, the run goes on and
says so in one line, naming the frames.
"""

from __future__ import annotations

import logging

import numpy as np
import torch

from flexiclip.clipart.clipart import Clipart
from flexiclip.deform.arap import ARAPDeformer
from flexiclip.guidance.keyframes import interpolate_poses, parse_keyframes
from flexiclip.mesh.mesh import Mesh
from flexiclip.metrics.shape_integrity import ShapeIntegrity, shape_integrity
from flexiclip.motion.presets import build_keyframes
from flexiclip.rig.body import Body
from flexiclip.rig.body_labels import body_of

__all__ = ["AMPLITUDE_STEPS", "motion_key_poses", "preview_integrity", "describe_wreck"]

log = logging.getLogger(__name__)

#: Factors of the asked amplitude tried in turn until the preview keeps its shape.
AMPLITUDE_STEPS = (1.0, 0.75, 0.55, 0.4)


def preview_integrity(mesh: Mesh, frame_poses: np.ndarray) -> ShapeIntegrity:
    """Shape checks of the ARAP-posed mesh at every frame.

    Parameters
    ----------
    mesh : Mesh
        The run's mesh (rest vertices ``(V, 2)``, faces ``(F, 3)``, keypoint vertices).
    frame_poses : np.ndarray
        ``(N, M, 2)`` keypoints per frame.
    """
    with torch.no_grad():
        verts = ARAPDeformer(mesh)(torch.as_tensor(frame_poses, dtype=torch.float32))
    return shape_integrity(verts.double().numpy(), mesh.faces, mesh.vertices)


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


def motion_key_poses(name: str, clipart: Clipart, mesh: Mesh, *, frames: int, cycles: float, amplitude: float,
                     part: str | None = None, body: Body | None = None) -> tuple[np.ndarray, np.ndarray, bool]:
    """Key times, poses and looping of built-in motion ``name``, at the largest amplitude
    (of :data:`AMPLITUDE_STEPS` × ``amplitude``) whose in-betweens keep the mesh's shape.

    Parameters
    ----------
    name : str
        The motion.
    clipart : Clipart
        Its rig (keypoints ``(M, 2)``, edges) and silhouette (for the body labels).
    mesh : Mesh
        The run's mesh.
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
    edges = np.asarray(clipart.rig.edges, dtype=np.int64).reshape(-1, 2)
    best = None
    for factor in AMPLITUDE_STEPS:
        data = build_keyframes(name, clipart.rig, frames=frames, cycles=cycles, amplitude=amplitude * factor,
                               size=clipart.size, body=body, part=part)
        times, poses, loop = parse_keyframes(data, clipart.rig.keypoints, clipart.size, f"motion {name!r}")
        report = preview_integrity(mesh, interpolate_poses(times, poses, frames, loop, edges))
        broken = sum(len(v) for v in report.violations.values())
        if best is None or broken < best[4]:
            best = (times, poses, loop, report, broken)
        if report.passed:
            if factor < 1.0:
                log.warning("flexiclip: --motion %s: amplitude lowered to %.2f so the figure keeps its shape",
                            name, amplitude * factor)
            return times, poses, loop
    times, poses, loop, report, _ = best
    log.warning("flexiclip: --motion %s may wreck this figure: %s (try --part or a lower --amplitude)",
                name, describe_wreck(report))
    return times, poses, loop
