"""A built-in motion run again when its trained clip still lost its shape.

:func:`~flexiclip.train.motion_fit.fit_motion` judges an ARAP preview, and the trained
deformation can stretch a joint about 20 % more than it. So after training,
:func:`rerun_config` checks the clip itself
(:func:`~flexiclip.metrics.shape_integrity.shape_integrity`) and, where it broke, gives
the config of one more try, at most :data:`RERUNS` times:

1. the part it moved at :data:`RERUN_STEP` times the amplitude it used, while lowering
   helps (the worst stretch fell by at least :data:`MIN_GAIN`) and the amplitude stays at
   or above ``RERUN_STEP²`` of the asked one;
2. otherwise, for ``wave`` without ``--part``, another part that may wave (the other arm,
   a wing, ...) at the asked amplitude;
3. otherwise the clip is kept as it is, and the run's shape check says so.

Training hardly changes a try's worst stretch: over whole runs on emoji and drawings it
moved by 0–7 %, and the fold repair of the final clip lowered it by up to 10 %. So a try
whose clip is already far past the limit after :data:`EARLY_STEP` steps
(:func:`clearly_broken`: its worst stretch past :data:`EARLY_MARGIN` times
:data:`~flexiclip.metrics.shape_integrity.STRETCH_LIMIT`) is judged then, and its rerun
starts without the rest of its training. A try near the limit trains to its end and is
judged on its final clip.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field

import numpy as np

from flexiclip.clipart.clipart import Clipart
from flexiclip.errors import InputError
from flexiclip.mesh.mesh import Mesh
from flexiclip.metrics.shape_integrity import STRETCH_LIMIT, shape_integrity
from flexiclip.motion.presets import available_motions
from flexiclip.motion.presets.parts import WAVE_LABELS
from flexiclip.rig.body_labels import body_of
from flexiclip.train.config import RunConfig
from flexiclip.train.motion_keys import motion_key_poses

__all__ = ["EARLY_MARGIN", "EARLY_STEP", "MIN_GAIN", "RERUNS", "RERUN_STEP", "Attempt", "Reruns", "clearly_broken",
           "may_rerun", "rerun_config"]

log = logging.getLogger(__name__)

#: Most tries after the first.
RERUNS = 3
#: Each lower try's amplitude, as a fraction of the one before.
RERUN_STEP = 0.8
#: A lower amplitude helped when the worst stretch fell by this fraction.
MIN_GAIN = 0.05
#: Steps after which a try that is clearly broken is judged (module docstring).
EARLY_STEP = 3
#: Clearly broken: the worst stretch past this multiple of ``STRETCH_LIMIT``.
EARLY_MARGIN = 1.2


@dataclass(frozen=True)
class Attempt:
    """One trained try: the part and amplitude of its key poses ``(K, M, 2)`` and its worst stretch."""

    part: str | None
    amplitude: float
    stretch: float
    poses: np.ndarray


@dataclass
class Reruns:
    """The tries of one run, from the user's ``--amplitude`` and ``--part``."""

    asked_amplitude: float
    asked_part: str | None
    attempts: list[Attempt] = field(default_factory=list)


def may_rerun(cfg: RunConfig, reruns: Reruns, fitted: tuple[str | None, float] | None) -> bool:
    """Whether a try of ``cfg`` whose key poses used ``fitted`` is ever run again: a fitted built-in
    motion (``--motion NAME`` with its fit on, or already rerun), not key poses or a motion file of the user's."""
    return bool(cfg.motion and cfg.motion in available_motions() and fitted is not None
                and (cfg.motion_fit or reruns.attempts))


def clearly_broken(vertices: np.ndarray, mesh: Mesh) -> bool:
    """Whether ``(N, V, 2)`` meshes of a try in training stretch a face past ``EARLY_MARGIN × STRETCH_LIMIT``."""
    report = shape_integrity(vertices, mesh.faces, np.asarray(mesh.vertices, dtype=np.float64))
    return bool(report.worst["stretch"] > EARLY_MARGIN * STRETCH_LIMIT)


def rerun_config(cfg: RunConfig, reruns: Reruns, fitted: tuple[str | None, float] | None, poses: np.ndarray,
                 vertices: np.ndarray, mesh: Mesh, clipart: Clipart) -> RunConfig | None:
    """The config of the next try of a built-in motion whose trained clip lost its shape.

    Parameters
    ----------
    cfg : RunConfig
        The resolved config of the try just trained.
    reruns : Reruns
        The tries so far; this one is appended when it broke.
    fitted : tuple or None
        ``(part, amplitude)`` its key poses used (``KeyPoses.fitted``; None for key poses
        of the user's own and motion files, which are never rerun).
    poses : np.ndarray
        ``(K, M, 2)`` its key poses.
    vertices : np.ndarray
        ``(N, V, 2)`` its final meshes, before any framing.
    mesh : Mesh
        The rest mesh.
    clipart : Clipart
        The figure (its rig and silhouette, for the parts that may wave).

    Returns
    -------
    RunConfig or None
        The next try (module docstring), with ``motion_fit`` off so that it runs exactly that
        part and amplitude (and ``config.yaml`` reruns it as it ran), or None: the clip kept its
        shape, the motion is not a fitted built-in one (``--no-motion-fit``), or no try is left.
    """
    if fitted is None or not may_rerun(cfg, reruns, fitted):
        return None
    report = shape_integrity(vertices, mesh.faces, np.asarray(mesh.vertices, dtype=np.float64))
    if report.passed:
        return None
    part, used = fitted
    reruns.attempts.append(Attempt(part, used, report.worst["stretch"], np.asarray(poses)))
    if len(reruns.attempts) > RERUNS:
        return None
    prev = reruns.attempts[-2] if len(reruns.attempts) > 1 else None
    helped = prev is None or prev.part != part or report.worst["stretch"] <= (1 - MIN_GAIN) * prev.stretch
    lower = round(used * RERUN_STEP, 4)
    if helped and lower >= reruns.asked_amplitude * RERUN_STEP**2 - 1e-9:
        nxt, what = dataclasses.replace(cfg, motion_part=part, motion_amplitude=lower), f"at amplitude {lower:g}"
    else:
        other = _untried_part(cfg, reruns, clipart)
        if other is None:
            return None
        nxt = dataclasses.replace(cfg, motion_part=other, motion_amplitude=reruns.asked_amplitude)
        what = f"moving the {other}"
    # exactly this part and amplitude: the preview must not lower it again (its stretch is not
    # monotonic in the amplitude), and config.yaml then reruns this very try
    nxt = dataclasses.replace(nxt, motion_fit=False)
    log.warning("--motion %s: the trained clip lost its shape (%s), so it runs again %s "
                "(--no-motion-fit keeps the first run)", cfg.motion, report.describe(), what)
    return nxt


def _untried_part(cfg: RunConfig, reruns: Reruns, clipart: Clipart) -> str | None:
    """For ``wave`` without ``--part``: the first part that may wave whose key poses no try used."""
    if cfg.motion != "wave" or reruns.asked_part is not None:
        return None
    body = body_of(clipart.rig, mask=clipart.alpha > 0.5, size=clipart.size)
    names = list(dict.fromkeys(p.name for label in WAVE_LABELS for p in body.find(label)))
    for name in names:
        if any(a.part == name for a in reruns.attempts):
            continue
        used = False
        for a in reruns.attempts:  # the motion's own choice (part None) is one of the named parts
            try:
                _, poses, _ = motion_key_poses(cfg.motion, clipart, frames=cfg.frames, cycles=cfg.motion_cycles,
                                               amplitude=a.amplitude, part=name, body=body)
            except InputError:
                used = True
                break
            if poses.shape == a.poses.shape and np.allclose(poses, a.poses):
                used = True
                break
        if not used:
            return name
    return None
