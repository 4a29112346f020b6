"""How closely a posed rig follows a clip: the acceptance metric of retargeting.

For every mapped **limb** segment (arm and leg parts; :mod:`flexiclip.mocap.retarget`)
whose frontal projection does not degenerate (:func:`~flexiclip.mocap.planes.degenerates`),
the 2D angle of the rig's bone at each frame is compared with the clip's bone on the
frontal plane (seen as the drawing is: a back view mirrored, turned onto the body's up).
By default both are absolute directions (the retargeting's default, ``absolute``);
``relative=True`` compares **turns** since frame 0 instead (directions ``relative``).
The error is the mean absolute angle difference over bones and frames, in degrees
(frame 0 included: a run starts at the drawing's rest pose); ``still`` is the same
for the rig held at rest, and ``ratio = error / still``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexiclip.mocap.clip import PoseClip
from flexiclip.mocap.planes import degenerates
from flexiclip.mocap.retarget import _Screen, _segments
from flexiclip.rig.body import Body

__all__ = ["FollowError", "follow_error"]

LIMBS = ("arm", "leg")


@dataclass(frozen=True)
class FollowError:
    """Mean absolute bone-angle errors in degrees (module docstring)."""

    error: float
    still: float
    bones: int

    @property
    def ratio(self) -> float:
        """``error / still`` (0 when the still rig makes no error)."""
        return self.error / self.still if self.still > 1e-12 else 0.0


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.abs((a + np.pi) % (2 * np.pi) - np.pi)


def follow_error(keypoints: np.ndarray, rest: np.ndarray, body: Body, clip: PoseClip,
                 relative: bool = False) -> FollowError:
    """Bone-angle error of ``(N, M, 2)`` rig keypoints against ``clip`` sampled at the same ``N`` frames.

    Parameters
    ----------
    keypoints : np.ndarray
        ``(N, M, 2)`` the run's keypoints (``trajectories.json``), canvas px.
    rest : np.ndarray
        ``(M, 2)`` the rig at rest.
    body : Body
        The rig's labels.
    clip : PoseClip
        ``N`` frames (:func:`~flexiclip.mocap.clip.sample_clip` onto the run's frames).
    relative : bool
        Compare turns since frame 0 rather than absolute directions (default).
    """
    screen = _Screen(clip, body)
    errors: list[np.ndarray] = []
    still: list[np.ndarray] = []
    for seg in _segments(body, clip, {}, False):  # the default (absolute) mapping: its girdle is not scored
        part = next(p for p in body.parts if p.name == seg.part)
        if part.label not in LIMBS:
            continue
        v = screen.vectors(*seg.clip)
        if screen.frame is not None and degenerates(v, *screen.frame.frontal()):
            continue
        target = screen.project(v, screen.frontal())
        ids = [part.base, *[(i,) for i in part.chain]]
        a, b = list(ids[seg.a]), list(ids[seg.b])
        bone = keypoints[:, b].mean(axis=1) - keypoints[:, a].mean(axis=1)
        rest_bone = rest[b].mean(axis=0) - rest[a].mean(axis=0)
        want = np.arctan2(target[:, 1], target[:, 0])
        got = np.arctan2(bone[:, 1], bone[:, 0])
        held = np.full_like(want, np.arctan2(rest_bone[1], rest_bone[0]))
        if relative:
            want, got, held = want - want[0], got - got[0], held - held[0]
        errors.append(_wrap(got - want))
        still.append(_wrap(held - want))
    if not errors:
        return FollowError(0.0, 0.0, 0)
    return FollowError(float(np.degrees(np.mean(errors))), float(np.degrees(np.mean(still))), len(errors))
