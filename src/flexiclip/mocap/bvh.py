"""BVH motion capture: parse the hierarchy and motion, and forward kinematics.

Conventions
-----------
* A joint's local transform is a translation, its ``OFFSET`` plus any position
  channels, then a rotation: the product of its rotation channels **in the
  order listed** (``Zrotation Xrotation Yrotation`` is ``Rz @ Rx @ Ry``), on
  column vectors, angles in degrees. Any order and any subset of the six
  channels is read.
* World positions: ``p_j = p_parent + R_parent @ t_j`` and
  ``R_j = R_parent @ R_local_j``.
* An ``End Site`` is a joint without channels named ``<parent>_end``.
* Files over :data:`MAX_BYTES` or declaring more than :data:`MAX_FRAMES` frames
  are refused before their motion is read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexiclip.errors import InputError

__all__ = ["MAX_BYTES", "MAX_FRAMES", "BvhClip", "parse_bvh", "read_bvh", "rotation_matrices"]

#: The most frames a clip may declare (about 55 minutes at 30 fps).
MAX_FRAMES = 100_000
#: The largest BVH file read (bytes).
MAX_BYTES = 200_000_000
_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class BvhClip:
    """A parsed BVH file.

    Attributes
    ----------
    names : tuple[str, ...]
        ``J`` joint names in file order (End Sites as ``<parent>_end``).
    parents : tuple[int, ...]
        Parent index per joint, ``-1`` for the root.
    offsets : np.ndarray
        ``(J, 3)`` OFFSET of every joint.
    channels : tuple[tuple[str, ...], ...]
        Lower-case channel names per joint (``"xposition"``, ``"zrotation"``).
    motion : np.ndarray
        ``(F, C)`` channel values per frame, ``C = sum(len(c) for c in channels)``.
    frame_time : float
        Seconds per frame.
    """

    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray
    channels: tuple[tuple[str, ...], ...]
    motion: np.ndarray
    frame_time: float

    @property
    def frames(self) -> int:
        """Number of frames ``F``."""
        return int(self.motion.shape[0])

    def positions(self) -> np.ndarray:
        """``(F, J, 3)`` world positions of every joint and End Site (forward kinematics)."""
        f = self.frames
        pos = np.zeros((f, len(self.names), 3))
        rot = np.zeros((f, len(self.names), 3, 3))
        column = 0
        for j, (parent, chans) in enumerate(zip(self.parents, self.channels)):
            values = self.motion[:, column: column + len(chans)]
            column += len(chans)
            t = np.broadcast_to(self.offsets[j], (f, 3)).copy()
            local = np.broadcast_to(np.eye(3), (f, 3, 3)).copy()
            for k, name in enumerate(chans):
                axis = _AXES[name[0]]
                if name.endswith("position"):
                    t[:, axis] += values[:, k]
                else:
                    local = local @ rotation_matrices(axis, values[:, k])
            if parent < 0:
                pos[:, j], rot[:, j] = t, local
            else:
                pos[:, j] = pos[:, parent] + np.einsum("fij,fj->fi", rot[:, parent], t)
                rot[:, j] = rot[:, parent] @ local
        return pos


def rotation_matrices(axis: int, degrees: np.ndarray) -> np.ndarray:
    """``(F, 3, 3)`` right-handed rotations about axis 0/1/2 (x/y/z) by ``(F,)`` degrees."""
    a = np.radians(np.asarray(degrees, dtype=np.float64))
    c, s = np.cos(a), np.sin(a)
    m = np.zeros((a.shape[0], 3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[:, axis, axis] = 1.0
    m[:, i, i] = c
    m[:, j, j] = c
    m[:, i, j] = -s
    m[:, j, i] = s
    return m


def _floats(tokens: list[str], where: str) -> list[float]:
    try:
        values = [float(t) for t in tokens]
    except ValueError:
        raise InputError(f"{where}: a value is not a number") from None
    if not all(math.isfinite(v) for v in values):
        raise InputError(f"{where}: a value is not finite (NaN or infinity)")
    return values


def parse_bvh(text: str, source: str = "BVH") -> BvhClip:
    """Parse the text of a BVH file.

    Parameters
    ----------
    text : str
        The whole file.
    source : str
        Its name, for messages.

    Raises
    ------
    InputError
        Anything malformed: no hierarchy, unbalanced braces, bad channels, zero or
        too many frames, a frame with the wrong number of values, fewer frames
        than declared, NaN or infinite values.
    """
    lines = text.splitlines()
    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float]] = []
    channels: list[tuple[str, ...]] = []
    stack: list[int] = []
    pending: int | None = None
    i = 0
    while i < len(lines) and not lines[i].strip():
        i += 1
    if i >= len(lines) or lines[i].strip().upper() != "HIERARCHY":
        raise InputError(f"{source}: not a BVH file (no HIERARCHY line)")
    i += 1
    while i < len(lines):
        tokens = lines[i].split()
        i += 1
        if not tokens:
            continue
        key = tokens[0].upper()
        if key in ("ROOT", "JOINT") or (key == "END" and len(tokens) > 1 and tokens[1].upper() == "SITE"):
            if key == "END":
                if not stack:
                    raise InputError(f"{source}: line {i}: End Site outside a joint")
                name = f"{names[stack[-1]]}_end"
            else:
                if len(tokens) < 2:
                    raise InputError(f"{source}: line {i}: {tokens[0]} without a name")
                if key == "ROOT" and names:
                    raise InputError(f"{source}: line {i}: more than one ROOT")
                name = " ".join(tokens[1:])
            names.append(name)
            parents.append(stack[-1] if stack else -1)
            offsets.append([0.0, 0.0, 0.0])
            channels.append(())
            pending = len(names) - 1
        elif key == "{":
            if pending is None:
                raise InputError(f"{source}: line {i}: '{{' without a joint")
            stack.append(pending)
            pending = None
        elif key == "}":
            if not stack:
                raise InputError(f"{source}: line {i}: unbalanced '}}'")
            stack.pop()
        elif key == "OFFSET":
            if not stack or len(tokens) != 4:
                raise InputError(f"{source}: line {i}: OFFSET needs three numbers inside a joint")
            offsets[stack[-1]] = _floats(tokens[1:], f"{source}: line {i}")
        elif key == "CHANNELS":
            if not stack or len(tokens) < 2 or not tokens[1].isdigit() or len(tokens) != 2 + int(tokens[1]):
                raise InputError(f"{source}: line {i}: CHANNELS needs a count and that many names")
            chans = tuple(t.lower() for t in tokens[2:])
            if any(c not in {f"{a}{k}" for a in "xyz" for k in ("position", "rotation")} for c in chans):
                raise InputError(f"{source}: line {i}: unknown channel in {' '.join(tokens[2:])}")
            channels[stack[-1]] = chans
        elif key == "MOTION":
            break
        else:
            raise InputError(f"{source}: line {i}: unexpected {tokens[0]!r} in the hierarchy")
    else:
        raise InputError(f"{source}: truncated (no MOTION section)")
    if stack or pending is not None or not names:
        raise InputError(f"{source}: truncated hierarchy (unbalanced braces)")
    frames, frame_time, i = _header(lines, i, source)
    width = sum(len(c) for c in channels)
    rows = [ln for ln in lines[i:] if ln.strip()]
    if len(rows) < frames:
        raise InputError(f"{source}: truncated: {frames} frames declared, {len(rows)} found")
    if len(rows) > frames:
        raise InputError(f"{source}: {len(rows)} frames found, {frames} declared")
    motion = np.zeros((frames, width))
    for f, row in enumerate(rows):
        values = row.split()
        if len(values) != width:
            raise InputError(f"{source}: frame {f}: {len(values)} values, the channels need {width}")
        motion[f] = _floats(values, f"{source}: frame {f}")
    return BvhClip(tuple(names), tuple(parents), np.asarray(offsets, dtype=np.float64), tuple(channels),
                   motion, frame_time)


def _header(lines: list[str], i: int, source: str) -> tuple[int, float, int]:
    """``Frames:`` and ``Frame Time:`` after MOTION → (frames, seconds per frame, next line)."""
    found: dict[str, str] = {}
    while i < len(lines) and len(found) < 2:
        line = lines[i].strip()
        i += 1
        if not line:
            continue
        head, _, value = line.partition(":")
        key = head.strip().lower()
        if key not in ("frames", "frame time"):
            raise InputError(f"{source}: line {i}: expected 'Frames:' and 'Frame Time:' after MOTION")
        found[key] = value.strip()
    if len(found) < 2:
        raise InputError(f"{source}: truncated (no 'Frames:' / 'Frame Time:')")
    try:
        frames, frame_time = int(found["frames"]), float(found["frame time"])
    except ValueError:
        raise InputError(f"{source}: bad 'Frames:' or 'Frame Time:' value") from None
    if frames < 1:
        raise InputError(f"{source}: the clip has no frames")
    if frames > MAX_FRAMES:
        raise InputError(f"{source}: {frames} frames; at most {MAX_FRAMES} are read (cut the clip)")
    if not (math.isfinite(frame_time) and frame_time > 0):
        raise InputError(f"{source}: 'Frame Time' must be a positive number")
    return frames, frame_time, i


def read_bvh(path: Path) -> BvhClip:
    """Parse the BVH file at ``path`` (see :func:`parse_bvh`; larger than :data:`MAX_BYTES` is refused)."""
    try:
        if path.stat().st_size > MAX_BYTES:
            raise InputError(f"{path}: larger than {MAX_BYTES // 1_000_000} MB")
        text = path.read_text(encoding="utf-8-sig", errors="replace")
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror or exc}") from None
    return parse_bvh(text, str(path))
