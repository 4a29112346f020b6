"""A built-in motion fitted to the figure: another part, or a lower amplitude, where the
first choice would wreck the drawing.

Before a run optimises anything, :func:`fit_motion` previews each candidate (the
motion's own choice at the asked amplitude first) with the ARAP deformation of its
in-between poses on the run's mesh, and checks the preview's shape
(:func:`~flexiclip.metrics.shape_integrity.shape_integrity`: stretch ≤ 2×, no third of
the figure thrown far; folded faces are not judged, since the run unfolds them and the
preview does not). The first candidate that keeps its shape is
used; when it is not the asked one, one line says what changed and how to ask for it
anyway. The preview costs about 0.1 s per candidate on a 600-face mesh.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import torch

from flexiclip.clipart.clipart import Clipart
from flexiclip.deform.arap import ARAPDeformer
from flexiclip.errors import InputError
from flexiclip.guidance.keyframes import interpolate_poses
from flexiclip.mesh.mesh import Mesh
from flexiclip.metrics.shape_integrity import FAR_AREA_LIMIT, STRETCH_LIMIT, ShapeIntegrity, shape_integrity
from flexiclip.motion.presets.parts import WAVE_LABELS
from flexiclip.rig.body import Body
from flexiclip.rig.body_labels import body_of
from flexiclip.train.motion_keys import motion_key_poses

__all__ = ["AMPLITUDE_STEPS", "FittedMotion", "fit_motion", "motion_candidates"]

log = logging.getLogger(__name__)

#: Amplitudes tried after the asked one fails, as fractions of it.
AMPLITUDE_STEPS = (1.0, 0.8, 0.65)


@dataclass(frozen=True)
class FittedMotion:
    """The key poses chosen, what they were chosen from, and their preview's shape.

    Attributes
    ----------
    times, poses, loop
        As :func:`~flexiclip.train.motion_keys.motion_key_poses`: ``(K,)``, ``(K, M, 2)``.
    part : str or None
        The part moved (``None``: the motion's own choice).
    amplitude : float
    preview : ShapeIntegrity
        The shape checks of the chosen candidate's ARAP preview.
    changed : bool
        Whether this is not the asked part and amplitude.
    """

    times: np.ndarray
    poses: np.ndarray
    loop: bool
    part: str | None
    amplitude: float
    preview: ShapeIntegrity
    changed: bool


def motion_candidates(name: str, body: Body, part: str | None, amplitude: float) -> list[tuple[str | None, float]]:
    """``(part, amplitude)`` to try, in order: the asked one, then (only when no part was
    asked, for ``wave``) every other part the motion may move, then each at the lower
    :data:`AMPLITUDE_STEPS`."""
    parts: list[str | None] = [part]
    if part is None and name == "wave":
        for label in WAVE_LABELS:
            parts += [p.name for p in body.find(label) if p.name not in parts]
    return [(p, amplitude * step) for step in AMPLITUDE_STEPS for p in parts]


def fit_motion(name: str, clipart: Clipart, mesh: Mesh, *, frames: int, cycles: float, amplitude: float,
               part: str | None = None, stretch_limit: float = STRETCH_LIMIT) -> FittedMotion:
    """The key poses of built-in motion ``name`` that keep the figure's shape in preview.

    Parameters
    ----------
    name : str
        The motion.
    clipart : Clipart
        Its rig and silhouette.
    mesh : Mesh
        The run's rest mesh (canvas px), deformed by ARAP for the preview.
    frames, cycles, amplitude, part
        As ``--frames``, ``--cycles``, ``--amplitude``, ``--part``.
    stretch_limit : float
        Largest preview stretch that keeps the shape (the run's check: 2×).

    Returns
    -------
    FittedMotion
        The first candidate of :func:`motion_candidates` whose preview keeps its shape,
        or the asked one when none does (the run's own shape check then says so).

    Raises
    ------
    InputError
        As :func:`~flexiclip.train.motion_keys.motion_key_poses` for the asked candidate.
    """
    body = body_of(clipart.rig, mask=clipart.alpha > 0.5, size=clipart.size)
    edges = np.asarray(clipart.rig.edges, dtype=np.int64).reshape(-1, 2)
    arap = ARAPDeformer(mesh)
    rest = np.asarray(mesh.vertices, dtype=np.float64)
    first: FittedMotion | None = None
    tried: list[np.ndarray] = []
    for k, (cand_part, cand_amp) in enumerate(motion_candidates(name, body, part, amplitude)):
        try:
            times, poses, loop = motion_key_poses(name, clipart, frames=frames, cycles=cycles, amplitude=cand_amp,
                                                  part=cand_part, body=body)
        except InputError:
            if k == 0:
                raise
            continue
        if any(p.shape == poses.shape and np.array_equal(p, poses) for p in tried):
            continue  # the motion's own choice is one of the named parts
        tried.append(poses)
        with torch.no_grad():
            frame_poses = interpolate_poses(times, poses, frames, loop, edges)
            verts = arap(torch.as_tensor(frame_poses, dtype=torch.float32)).double().numpy()
        preview = shape_integrity(verts, mesh.faces, rest)
        fitted = FittedMotion(times, poses, loop, cand_part, cand_amp, preview, changed=k > 0)
        if first is None:
            first = fitted
        w = preview.worst
        if w["stretch"] <= stretch_limit and w["far_area"] <= FAR_AREA_LIMIT:
            if fitted.changed:
                _say(name, part, amplitude, fitted, first.preview)
            return fitted
    assert first is not None  # the asked candidate either built or raised
    return first


def _say(name: str, part: str | None, amplitude: float, fitted: FittedMotion, asked: ShapeIntegrity) -> None:
    """One line: what the asked motion would do to the figure, and what is used instead."""
    what = []
    if fitted.part != part:
        what.append(f"moves the {fitted.part}")
    if fitted.amplitude != amplitude:
        what.append(f"uses amplitude {fitted.amplitude:.2g}")
    log.warning("--motion %s: the first choice would break the drawing (%s, in an ARAP preview), so it %s "
                "instead (--no-motion-fit keeps the first choice)", name, asked.describe(), " and ".join(what))

