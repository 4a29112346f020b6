"""Keyframes guidance: key poses → smooth in-between poses → ARAP target video.

A keyframes file lists keypoint poses at a few moments; the in-betweens are a
cubic spline through them (periodic when the clip loops), the poses deform the
rest mesh with the ARAP deformer, and the rendered frames become the target of
:class:`~flexiclip.guidance.target.TargetGuidance`. This is the offline
way to get a real animation.

File format (JSON)::

    {"format": "flexiclip-keyframes", "version": 1,
     "size": 256,                      # canvas size the coordinates refer to
     "loop": true,                     # optional: last pose returns to the first
     "keyframes": [
        {"t": 0.0, "offsets": {}},                   # t in [0, 1] of the clip
        {"t": 0.5, "offsets": {"3": [12, -20]}},     # keypoint index -> [dx, dy] px
        {"t": 0.25, "keypoints": [[x, y], ...]}      # or all M absolute positions
     ]}
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from flexiclip.errors import InputError
from flexiclip.motion.clip_time import frame_params, key_frame_indices, key_frame_positions, period_frames
from flexiclip.motion.cubic_spline import cubic_spline
from flexiclip.motion.monotone_spline import monotone_spline
from flexiclip.motion.pose_angles import angles_to_pose, bone_tree, pose_to_angles

log = logging.getLogger(__name__)


def load_keyframes(path: Path, rest_keypoints: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray, bool]:
    """Read a keyframes file.

    Parameters
    ----------
    path : Path
        Keyframes JSON (format above).
    rest_keypoints : np.ndarray
        ``(M, 2)`` rest keypoints in canvas px (offsets are relative to them).
    size : int
        Canvas size of the run; coordinates are rescaled from the file's ``size``.

    Returns
    -------
    times : np.ndarray
        ``(K,)`` sorted key times in [0, 1].
    poses : np.ndarray
        ``(K, M, 2)`` keypoint positions in canvas px.
    loop : bool
        Whether the clip loops.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"keyframes file not found: {path}")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{path.name}: not valid JSON ({exc})") from None
    return parse_keyframes(data, rest_keypoints, size, path.name)


def parse_keyframes(data: object, rest_keypoints: np.ndarray, size: int,
                    name: str = "keyframes") -> tuple[np.ndarray, np.ndarray, bool]:
    """Key times, poses and loop flag of a keyframes JSON object (see :func:`load_keyframes`)."""
    if not isinstance(data, dict) or not isinstance(data.get("keyframes"), list) or not data["keyframes"]:
        raise InputError(f"{name}: expected an object with a non-empty 'keyframes' list")
    m = rest_keypoints.shape[0]
    try:
        scale = size / float(data.get("size", size))
    except (TypeError, ValueError):
        raise InputError(f"{name}: 'size' must be a number") from None
    times, poses = [], []
    for k, frame in enumerate(data["keyframes"]):
        where = f"{name}: keyframe {k}"
        if not isinstance(frame, dict) or "t" not in frame:
            raise InputError(f"{where} needs a time 't' in [0, 1]")
        try:
            t = float(frame["t"])
        except (TypeError, ValueError):
            raise InputError(f"{where} has a non-numeric time {frame['t']!r}") from None
        if not 0.0 <= t <= 1.0:
            raise InputError(f"{where} has t={t}, outside [0, 1]")
        if "keypoints" in frame:
            try:
                pose = np.asarray(frame["keypoints"], dtype=np.float64) * scale
            except (TypeError, ValueError):
                raise InputError(f"{where}: 'keypoints' must be a list of [x, y] pairs") from None
            if pose.shape != (m, 2):
                raise InputError(f"{where} has {pose.shape[0] if pose.ndim else 0} keypoints, the rig has {m}")
        else:
            pose = rest_keypoints.astype(np.float64).copy()
            offsets = frame.get("offsets", {})
            if not isinstance(offsets, dict):
                raise InputError(f"{where}: 'offsets' must map keypoint index to [dx, dy]")
            for key, off in offsets.items():
                try:
                    i, d = int(key), np.asarray(off, dtype=np.float64)
                except (TypeError, ValueError):
                    raise InputError(f"{where}: bad offset entry {key!r}: {off!r}") from None
                if not 0 <= i < m or d.shape != (2,):
                    raise InputError(f"{where}: offset for keypoint {key} is invalid (the rig has {m} keypoints)")
                pose[i] += d * scale
        if not np.isfinite(pose).all():
            raise InputError(f"{where} has non-finite coordinates")
        times.append(t)
        poses.append(pose)
    order = np.argsort(times, kind="stable")
    times_arr = np.asarray(times)[order]
    if np.any(np.diff(times_arr) <= 0):
        raise InputError(f"{name}: two keyframes share the same time")
    return times_arr, np.stack(poses)[order], bool(data.get("loop", False))


def keyframes_json(times: np.ndarray, poses: np.ndarray, loop: bool, size: int) -> dict:
    """The keyframes JSON object (absolute keypoints) of key times and poses."""
    return {"format": "flexiclip-keyframes", "version": 1, "size": int(size), "loop": bool(loop),
            "keyframes": [{"t": float(t), "keypoints": np.asarray(p, dtype=np.float64).tolist()}
                          for t, p in zip(times, poses)]}


def key_frames(times: np.ndarray, num_frames: int, loop: bool = False) -> np.ndarray:
    """The written frame each key falls on, ``(K,)`` int in ``[0, N)`` (not necessarily distinct):
    ``round(t (N − 1))``, or ``round(t N) mod N`` in a loop
    (:func:`~flexiclip.motion.clip_time.key_frame_indices`)."""
    return key_frame_indices(times, num_frames, loop)


def snap_key_times(times: np.ndarray, num_frames: int, loop: bool = False) -> np.ndarray:
    """Key times moved to the frame they fall on, ``round(t P) / P`` with ``P = N − 1``
    (``P = N`` in a loop, :mod:`flexiclip.motion.clip_time`).

    A key pose is a promise about a frame: with ``N`` frames at ``u_t = t / (N − 1)``
    a key at ``t = 1/6`` of 24 frames is shown at frame 4 (``u = 0.174``), and an
    in-between curve through the key at ``0.167`` would miss it there by the motion of
    a sixth of a frame (1–2 px for a waving arm at 128 px). Snapped, the frame shows
    the key pose exactly. When two keys fall on the same frame (more keys than the
    clip has frames for) the times are returned unchanged, with a warning in the log:
    the in-betweens then pass through the keys between frames.
    """
    times = np.asarray(times, dtype=np.float64)
    if num_frames < 2:
        return times
    frames = key_frame_positions(times, num_frames, loop)
    same = np.flatnonzero(np.diff(frames) == 0)
    if same.size:
        k = int(same[0])
        log.warning("key poses at t=%g and t=%g both fall on frame %d of %d: key times are not snapped to "
                    "frames (use more --frames to show every key)", times[k], times[k + 1], frames[k], num_frames)
        return times
    return frames / float(period_frames(num_frames, loop))


def _knots(times: np.ndarray, poses: np.ndarray, num_frames: int, loop: bool) -> tuple[np.ndarray, np.ndarray]:
    """Snapped key times with the ends filled in: ``(n + 1,)`` knots from 0 to 1 and their
    ``(n + 1, M, 2)`` poses (looping: the last is the first pose; else the end keys are held)."""
    times = snap_key_times(times, num_frames, loop)
    if loop:
        keep = times < 1.0
        t_arr = np.concatenate([times[keep], [1.0]])
        p_arr = np.concatenate([poses[keep], poses[:1]], axis=0)
        if t_arr[0] > 0.0:  # shift so the cycle starts at a key
            t_arr = np.concatenate([[0.0], t_arr])
            p_arr = np.concatenate([p_arr[-1:], p_arr], axis=0)
        return t_arr, p_arr
    t_arr, p_arr = times, poses
    if t_arr[0] > 0.0:
        t_arr, p_arr = np.concatenate([[0.0], t_arr]), np.concatenate([p_arr[:1], p_arr])
    if t_arr[-1] < 1.0:
        t_arr, p_arr = np.concatenate([t_arr, [1.0]]), np.concatenate([p_arr, p_arr[-1:]])
    return t_arr, p_arr


def interpolate_poses(times: np.ndarray, poses: np.ndarray, num_frames: int, loop: bool = False,
                      edges: np.ndarray | None = None) -> np.ndarray:
    """Smooth in-between poses at the frame times ``u_t = t / (N − 1)`` (``t / N`` in a loop).

    Without ``edges`` the keypoint positions follow a C² cubic spline. With the
    skeleton's ``edges`` the poses are interpolated in joint-angle space
    (:func:`interpolate_pose_angles`): limbs keep their length and nothing passes
    beyond the keys.

    Parameters
    ----------
    times : np.ndarray
        ``(K,)`` increasing key times in [0, 1]; each is first snapped to its
        frame (:func:`snap_key_times`).
    poses : np.ndarray
        ``(K, M, 2)`` key poses.
    num_frames : int
        ``N``.
    loop : bool
        If true the motion is periodic: the pose at t = 1 equals the pose at t = 0
        (a key at t = 1 is replaced by the first pose), the spline is periodic, and the
        ``N`` frames are one period ``t = k / N`` (frame ``N`` would be frame 0).
    edges : np.ndarray | None
        ``(E, 2)`` skeleton edges: interpolate bone angles instead of positions.

    Returns
    -------
    np.ndarray
        ``(N, M, 2)`` poses; frame :func:`key_frames` of every key is exactly its pose
        (unless keys share a frame, see :func:`snap_key_times`).

    """
    u = frame_params(num_frames, loop)
    if len(times) == 1 or num_frames < 2:
        return np.repeat(poses[:1], num_frames, axis=0)
    t_arr, p_arr = _knots(times, poses, num_frames, loop)
    if loop and len(t_arr) < 3:
        return np.repeat(p_arr[:1], num_frames, axis=0)
    if edges is not None:
        return interpolate_pose_angles(t_arr, p_arr, u, edges, "periodic" if loop else "clamped")
    return cubic_spline(t_arr, p_arr, u, "periodic" if loop else "clamped")


def interpolate_pose_angles(knots: np.ndarray, poses: np.ndarray, u: np.ndarray, edges: np.ndarray,
                            ends: str = "clamped") -> np.ndarray:
    """In-between poses in joint-angle space: roots, bone angles and bone lengths each
    follow a monotone cubic (:func:`~flexiclip.motion.monotone_spline.monotone_spline`)
    through the keys, and forward kinematics rebuilds the keypoints.

    Each bone turns the shorter way between consecutive keys. Between two keys a
    bone's angle, length and the root's coordinates stay within the two keys' values,
    so the pose never passes beyond the user's own poses, and a bone of equal length
    in both keys keeps that length throughout. Keypoints joined by no edge move as
    roots of their own. Bones outside the spanning tree (the third side of a
    head–shoulders triangle) follow from the tree bones.

    Parameters
    ----------
    knots : np.ndarray
        ``(n + 1,)`` increasing key times.
    poses : np.ndarray
        ``(n + 1, M, 2)`` key poses (``"periodic"``: the last equals the first).
    u : np.ndarray
        ``(P,)`` times to evaluate.
    edges : np.ndarray
        ``(E, 2)`` skeleton edges.
    ends : str
        ``"clamped"`` or ``"periodic"``.

    Returns
    -------
    np.ndarray
        ``(P, M, 2)`` poses; at a knot, exactly its key pose (to rounding).
    """
    poses = np.asarray(poses, dtype=np.float64)
    tree = bone_tree(edges, poses.shape[1])
    roots, angles, lengths = pose_to_angles(poses, tree)
    angles = np.unwrap(angles, axis=0)  # the shorter turn between consecutive keys
    return angles_to_pose(monotone_spline(knots, roots, u, ends), monotone_spline(knots, angles, u, ends),
                          monotone_spline(knots, lengths, u, ends), tree)


def segments_for_keys(times: np.ndarray, num_frames: int) -> int:
    """Spline segments ``K`` that key poses at ``times`` call for.

    One segment per key interval when the keys are evenly spaced (``t = 0`` and
    ``t = 1`` count as keys), in general ``K = round(1 / shortest interval)`` so
    that no two keys share a segment; at most ``(N − 1) // 2`` (two frames per
    segment) and at least 1.

    Parameters
    ----------
    times : np.ndarray
        ``(K_keys,)`` key times in ``[0, 1]``.
    num_frames : int
        ``N`` frames of the clip.
    """
    knots = np.unique(np.clip(np.concatenate([[0.0], np.asarray(times, dtype=np.float64), [1.0]]), 0.0, 1.0))
    gaps = np.diff(knots)
    gaps = gaps[gaps > 1e-9]
    if gaps.size == 0:
        return 1
    return clamp_segments(round(1.0 / gaps.min()), num_frames)


def clamp_segments(k: int, num_frames: int) -> int:
    """``k`` spline segments limited to ``[1, (N − 1) // 2]``: at least two frames per segment."""
    return int(max(1, min(int(k), (num_frames - 1) // 2)))
