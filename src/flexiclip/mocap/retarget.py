"""Retarget a pose clip onto a rig's named parts: one pose per frame, the drawing's bone lengths.

For every labelled part (:class:`~flexiclip.rig.body.BodyPart`) the points
``[pivot, *chain]`` get canonical names (the rig's keypoint names, else by the
part's label and length: an arm is ``shoulder, elbow, wrist, hand``). Two
consecutively named points that the clip also has make a **segment**; it turns
as the clip's bone turns on the segment's plane (:mod:`flexiclip.mocap.planes`),
its length stays the drawing's.

Directions
----------
``absolute`` (default, as in AnimatedDrawings): a segment points where the clip's
bone points on its plane, so the drawing takes the clip's pose. The girdle (pelvis → hip,
neck → shoulder: a short sideways offset in a clip, drawn at any angle) is left as drawn and
turns with the torso, unless the retarget file maps it. A run's
trajectories start at the drawing's rest pose, so its first frame is the
drawing as drawn and the next ones take the clip's pose. ``relative``
(retarget file ``"directions"``): a segment's 2D angle is the drawing's own at
frame 0 plus the clip bone's turn since the clip's frame 0, so the drawing
keeps its own pose and every bone turns by exactly the clip's turn.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from flexiclip.mocap.clip import PoseClip
from flexiclip.mocap.joint_names import CANONICAL
from flexiclip.mocap.planes import Frame, clip_frame, degenerates, pca_axes
from flexiclip.rig.body import Body, BodyPart

__all__ = ["DEFAULT_DIRECTIONS", "Retarget", "Segment", "retarget"]

#: ``absolute`` or ``relative`` (module docstring).
DEFAULT_DIRECTIONS = "absolute"

_SEQUENCES = {"arm": ("shoulder", "elbow", "wrist", "hand"), "leg": ("hip", "knee", "ankle", "foot")}


@dataclass
class Segment:
    """One mapped stretch of a part: rig points ``a`` → ``b`` follow clip joints ``clip``."""

    part: str
    a: int  # index into the part's points [pivot, *chain]; 0 is the pivot
    b: int
    rig: tuple[Any, Any]  # keypoint index or base tuple (pivot), for retarget.json
    clip: tuple[str, str]
    plane: str = "auto"


@dataclass
class Retarget:
    """The result: ``poses`` ``(N, M, 2)`` canvas px, and the mapping used (``retarget.json``)."""

    poses: np.ndarray
    segments: list[Segment]
    root_scale: float


def _pivot_name(part: BodyPart, body: Body, parts: tuple[BodyPart, ...]) -> str | None:
    names = body.names
    if len(part.base) == 1:
        return _canonical(names[part.base[0]])
    if len(part.base) == 2:
        pair = {_canonical(names[i]) or "" for i in part.base}
        if {n.split("_", 1)[-1] for n in pair} == {"shoulder"}:
            return "neck"
        if {n.split("_", 1)[-1] for n in pair} == {"hip"}:
            return "pelvis"
        return "neck" if part.label == "head" else "pelvis" if part.label == "torso" else None
    return None


def _canonical(name: str | None) -> str | None:
    return name if name in CANONICAL else None


def point_names(part: BodyPart, body: Body) -> list[str | None]:
    """Canonical names of the part's points ``[pivot, *chain]`` (``None`` where unknown)."""
    pivot = _pivot_name(part, body, body.parts)
    chain = [_canonical(body.names[i]) for i in part.chain]
    if any(chain) or part.label not in _SEQUENCES or part.side is None:
        if part.label == "head" and not any(chain):
            chain[-1] = "head"
        if part.label == "head" and pivot is None:
            pivot = "neck"
        return [pivot, *chain]
    seq = [f"{part.side}_{j}" for j in _SEQUENCES[part.label]]
    shared = any(p is not part and p.label == part.label and p.base == part.base for p in body.parts)
    if shared or (pivot is not None and pivot in ("neck", "pelvis")):  # the pivot is the neck / pelvis
        return [pivot or ("neck" if part.label == "arm" else "pelvis"), *seq[: len(part.chain)]]
    if len(part.chain) == 1:
        return [seq[0], seq[2]]  # shoulder → wrist, hip → ankle
    return [seq[0], *seq[1: len(part.chain) + 1]]


def _angle(v: np.ndarray) -> np.ndarray:
    """``(N,)`` angles of ``(N, 2)`` vectors; a zero vector holds the angle of the frame before."""
    ang = np.arctan2(v[:, 1], v[:, 0])
    ok = np.hypot(v[:, 0], v[:, 1]) > 1e-9
    if not ok.any():
        return np.zeros(v.shape[0])
    first = int(np.argmax(ok))
    for i in range(v.shape[0]):
        if not ok[i]:
            ang[i] = ang[i - 1] if i > 0 else ang[first]
    return ang


def _rotate(v: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """``(N, 2)`` each of ``(N, 2)`` (or ``(2,)``) vectors turned by ``(N,)`` radians."""
    c, s = np.cos(angle), np.sin(angle)
    v = np.broadcast_to(v, (angle.shape[0], 2))
    return np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], axis=1)


class _Screen:
    """Clip vectors → screen vectors of the drawing (plane, view mirror, body up)."""

    def __init__(self, clip: PoseClip, body: Body) -> None:
        self.clip = clip
        self.frame: Frame | None = clip_frame(clip.joints) if clip.dims == 3 else None
        self.mirror = body.view == "back"
        up = np.asarray(body.up, dtype=np.float64)
        self.turn = float(np.arctan2(up[1], up[0]) - np.arctan2(-1.0, 0.0))

    def vectors(self, a: str, b: str) -> np.ndarray:
        return self.clip.joints[b] - self.clip.joints[a]

    def project(self, v: np.ndarray, axes: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
        if axes is None:  # 2D clip: image coordinates are the screen
            out = np.asarray(v, dtype=np.float64)[:, :2].copy()
        else:
            out = np.stack([v @ axes[0], -(v @ axes[1])], axis=1)
        if self.mirror:
            out[:, 0] = -out[:, 0]
        return _rotate(out, np.full(out.shape[0], self.turn)) if self.turn else out

    def frontal(self) -> tuple[np.ndarray, np.ndarray] | None:
        return self.frame.frontal() if self.frame is not None else None

    def axes(self, plane: str, part: BodyPart, vectors: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray] | None:
        if self.frame is None:
            return None
        if plane == "sagittal":
            return self.frame.sagittal(part.side)
        if plane == "pca":
            return pca_axes(np.concatenate(vectors), self.frame, part.side)
        return self.frame.frontal()

    def resolve(self, plane: str, v: np.ndarray) -> str:
        """``auto`` → ``frontal`` or ``pca`` for bone vectors ``(F, 3)``."""
        if plane != "auto":
            return plane
        if self.frame is None:
            return "frontal"
        return "pca" if degenerates(v, *self.frame.frontal()) else "frontal"


def _girdle(clip_bone: tuple[str, str]) -> bool:
    """Whether a clip bone runs from the pelvis to a hip or from the neck to a shoulder."""
    a, b = clip_bone
    return (a == "pelvis" and b.endswith("_hip")) or (a == "neck" and b.endswith("_shoulder"))


def _segments(body: Body, clip: PoseClip, overrides: dict[str, Any], relative: bool) -> list[Segment]:
    planes = overrides.get("planes", {})
    edits = {tuple(map(_key, s["rig"])): s for s in overrides.get("bones", [])}
    out: list[Segment] = []
    for part in body.parts:
        names = point_names(part, body)
        ids: list[Any] = [part.base if len(part.base) != 1 else part.base[0], *part.chain]
        if part.label == "torso":
            continue
        named = [k for k, n in enumerate(names) if n is not None]
        for a, b in zip(named, named[1:]):
            seg = Segment(part.name, a, b, (_key(ids[a]), _key(ids[b])), (str(names[a]), str(names[b])),
                          planes.get(part.name, "auto"))
            edit = edits.get(seg.rig)
            if edit is not None:
                if edit.get("clip") is None:
                    continue
                seg.clip = (str(edit["clip"][0]), str(edit["clip"][1]))
                seg.plane = str(edit.get("plane", seg.plane))
            elif not relative and _girdle(seg.clip):  # drawn at any angle: kept as drawn, turning with the torso
                continue
            if seg.clip[0] in clip.joints and seg.clip[1] in clip.joints:
                out.append(seg)
    return out


def _key(v: Any) -> Any:
    return tuple(int(x) for x in v) if isinstance(v, (list, tuple)) else int(v)


def retarget(clip: PoseClip, rest: np.ndarray, body: Body, overrides: dict[str, Any] | None = None) -> Retarget:
    """Pose the rig at every frame of ``clip`` (already sampled onto the run's frames).

    Parameters
    ----------
    clip : PoseClip
        ``N`` frames of canonical joints.
    rest : np.ndarray
        ``(M, 2)`` the rig's keypoints in canvas px.
    body : Body
        Its labels (:func:`~flexiclip.rig.body_labels.body_of`).
    overrides : dict, optional
        The retarget file's ``planes``, ``bones`` and ``root_scale``
        (:mod:`flexiclip.mocap.retarget_file`).

    Returns
    -------
    Retarget
        ``poses`` ``(N, M, 2)``; ``segments`` as used (planes resolved).
    """
    overrides = overrides or {}
    relative = overrides.get("directions", DEFAULT_DIRECTIONS) == "relative"
    rest = np.asarray(rest, dtype=np.float64)
    n, m = clip.frames, rest.shape[0]
    screen = _Screen(clip, body)
    segments = _segments(body, clip, overrides, relative)
    by_part: dict[str, list[Segment]] = {}
    for seg in segments:
        by_part.setdefault(seg.part, []).append(seg)
    dirs: dict[int, np.ndarray] = {}
    for part in body.parts:
        segs = by_part.get(part.name, [])
        vecs = [screen.vectors(*s.clip) for s in segs]
        for s, v in zip(segs, vecs):
            s.plane = screen.resolve(s.plane, v)
        pca = [v for s, v in zip(segs, vecs) if s.plane == "pca"]
        for s, v in zip(segs, vecs):
            angle = _angle(screen.project(v, screen.axes(s.plane, part, pca if s.plane == "pca" else vecs)))
            dirs[id(s)] = np.unwrap(angle) - angle[0] if relative else angle
    poses = np.repeat(rest[None], n, axis=0)
    torso = body.part("torso")
    pelvis_rest = rest[list(torso.base)].mean(axis=0) if torso is not None and torso.base else None
    turn = np.zeros(n)
    if torso is not None and pelvis_rest is not None and {"pelvis", "neck"} <= set(clip.joints):
        spine = rest[list(torso.chain)].mean(axis=0) - pelvis_rest
        spine_angle = np.unwrap(_angle(screen.project(screen.vectors("pelvis", "neck"), screen.frontal())))
        turn = spine_angle - (spine_angle[0] if relative else float(np.arctan2(spine[1], spine[0])))
    scale = float(overrides["root_scale"]) if "root_scale" in overrides else _root_scale(segments, clip, rest, body)
    shift = np.zeros((n, 2))
    if "pelvis" in clip.joints and pelvis_rest is not None:
        shift = scale * screen.project(clip.joints["pelvis"] - clip.joints["pelvis"][0], screen.frontal())
    limb_points = {i for p in body.parts if p.label != "torso" for i in p.chain}
    centre = pelvis_rest if pelvis_rest is not None else rest.mean(axis=0)
    for i in range(m):
        if i not in limb_points:
            poses[:, i] = centre + _rotate(rest[i] - centre, turn) + shift
    placed = set(range(m)) - limb_points
    todo = [p for p in body.parts if p.label != "torso"]
    for _ in range(len(todo) + 1):
        waiting = []
        for part in todo:
            if not set(part.base) <= placed:
                waiting.append(part)
                continue
            _pose_part(part, by_part.get(part.name, []), dirs, rest, poses, turn, centre, shift, relative)
            placed |= set(part.chain)
        todo = waiting
    return Retarget(poses, segments, scale)


def _pose_part(part: BodyPart, segs: list[Segment], dirs: dict[int, np.ndarray], rest: np.ndarray,
               poses: np.ndarray, turn: np.ndarray, centre: np.ndarray, shift: np.ndarray, relative: bool) -> None:
    """Lay the part's points out from its pivot, in place."""
    n = poses.shape[0]
    ids = list(part.chain)
    if part.base:
        pivot_rest = rest[list(part.base)].mean(axis=0)
        pivot = poses[:, list(part.base)].mean(axis=1)
    else:
        pivot_rest = centre
        pivot = centre + shift
    pts_rest = np.vstack([pivot_rest[None], rest[ids]])
    pts = np.zeros((n, len(ids) + 1, 2))
    pts[:, 0] = pivot
    starts = {s.a: s for s in segs}
    delta = turn.copy()
    k = 0
    while k < len(ids):
        seg = starts.get(k)
        end = seg.b if seg is not None else k + 1
        if seg is not None:
            rest_vec = pts_rest[seg.b] - pts_rest[seg.a]
            delta = dirs[id(seg)] - (0.0 if relative else float(np.arctan2(rest_vec[1], rest_vec[0])))
        for j in range(k + 1, end + 1):
            pts[:, j] = pts[:, k] + _rotate(pts_rest[j] - pts_rest[k], delta)
        k = end
    poses[:, ids] = pts[:, 1:]


def _root_scale(segments: list[Segment], clip: PoseClip, rest: np.ndarray, body: Body) -> float:
    """Drawing px per clip unit: mapped leg segments (else the torso), drawing over clip."""
    drawing = source = 0.0
    for seg in segments:
        part = next(p for p in body.parts if p.name == seg.part)
        if part.label != "leg":
            continue
        ids = [part.base, *[(i,) for i in part.chain]]
        drawing += float(np.linalg.norm(rest[list(ids[seg.b])].mean(axis=0) - rest[list(ids[seg.a])].mean(axis=0)))
        v = clip.joints[seg.clip[1]] - clip.joints[seg.clip[0]]
        source += float(np.median(np.linalg.norm(v, axis=1)))
    torso = body.part("torso")
    if source <= 1e-9 and torso is not None and torso.base and {"pelvis", "neck"} <= set(clip.joints):
        drawing = float(np.linalg.norm(rest[list(torso.chain)].mean(axis=0) - rest[list(torso.base)].mean(axis=0)))
        source = float(np.median(np.linalg.norm(clip.joints["neck"] - clip.joints["pelvis"], axis=1)))
    return drawing / source if source > 1e-9 else 0.0
