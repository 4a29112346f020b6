"""The key-pose editor's timeline scrub: the in-between pose of any frame, as the run makes it.

The run turns key poses into per-frame keypoint targets with
:meth:`flexiclip.train.components.KeyPoses.in_betweens` (joint-angle in-betweens,
:func:`~flexiclip.guidance.keyframes.interpolate_poses`, on the clip's time grid of
:mod:`flexiclip.motion.clip_time`); the scrub calls the same method on the same key
poses (the editor's keyframes dictionary read by the run's own reader), so what it
draws is what the run aims at. The previous and next key poses come along as onion
skins.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from flexiclip.guidance.keyframes import parse_keyframes, snap_key_times
from flexiclip.motion.clip_time import frame_params, period_frames
from flexiclip.train.components import KeyPoses
from flexiclip.ui.pose_editor import PoseEditor


@dataclass
class Scrubbed:
    """The pose of one frame of the clip.

    Attributes
    ----------
    frame : int
        Frame index ``k`` in ``[0, N)``.
    t : float
        Its clip time (``k / (N - 1)``, or ``k / N`` in a loop).
    pose : np.ndarray
        ``(M, 2)`` keypoints there, canvas px of the editor.
    previous, following : np.ndarray or None
        ``(M, 2)`` the key poses before and after ``t`` (onion skins); None without keys.
    on_key : bool
        Whether a key pose falls on this frame.
    """

    frame: int
    t: float
    pose: np.ndarray
    previous: np.ndarray | None
    following: np.ndarray | None
    on_key: bool

    def to_json(self) -> str:
        """``{"frame", "t", "keypoints"}`` as the page shows it (keypoints rounded to 1e-3 px)."""
        return json.dumps({"frame": self.frame, "t": round(self.t, 6),
                           "keypoints": np.round(self.pose, 3).tolist()})


def key_poses_of(editor: PoseEditor, edges: np.ndarray) -> KeyPoses | None:
    """The run's :class:`KeyPoses` of the editor's keys (None without keys), on the editor's canvas."""
    if not editor.keys:
        return None
    rest = np.asarray(editor.rest, dtype=np.float64)
    times, poses, loop = parse_keyframes(editor.to_keyframes(), rest, editor.size, "key poses")
    return KeyPoses(times, poses, loop, np.asarray(edges, dtype=np.int64).reshape(-1, 2))


def scrub(editor: PoseEditor, edges: np.ndarray, frames: int, t: float) -> Scrubbed:
    """The frame of an ``frames``-frame run nearest to clip time ``t`` and its in-between pose.

    Parameters
    ----------
    editor : PoseEditor
        The key poses (rest keypoints ``(M, 2)``).
    edges : np.ndarray
        ``(E, 2)`` skeleton edges (the run interpolates bone angles along them).
    frames : int
        ``N``, the run's frame count.
    t : float
        Clip time in ``[0, 1]``.
    """
    n = max(int(frames), 1)
    key = key_poses_of(editor, edges)
    loop = editor.loop if key is None else key.loop
    k = min(int(round(min(max(float(t), 0.0), 1.0) * period_frames(n, loop))), n - 1)
    u = float(frame_params(n, loop)[k])
    if key is None:
        return Scrubbed(k, u, np.array(editor.rest, dtype=np.float64), None, None, False)
    pose = key.in_betweens(n)[k]
    snapped = snap_key_times(key.times, n, loop)
    before, after = np.flatnonzero(snapped <= u + 1e-9), np.flatnonzero(snapped > u + 1e-9)
    prev = int(before[-1]) if before.size else (int(len(snapped) - 1) if loop else 0)
    nxt = int(after[0]) if after.size else (0 if loop else int(len(snapped) - 1))
    on_key = bool(np.isclose(snapped, u, atol=1e-9).any())
    return Scrubbed(k, u, pose, key.poses[prev], key.poses[nxt], on_key)


def describe(s: Scrubbed, frames: int) -> str:
    """The status line of a scrub: ``frame 3 of 9 (t = 0.375): in-between of the keys ...``."""
    where = "a key pose" if s.on_key else "in-between (the run's target pose here)"
    if s.previous is None:
        where = "no key poses yet (rest pose)"
    return f"frame {s.frame} of {int(frames)} (t = {s.t:.3g}): {where}"
