"""The planes 3D clip bones are projected onto: frontal, per-part PCA, sagittal.

Screen coordinates are canvas-like: x right, y down.

* **Up** is the world axis (±x, ±y, ±z) nearest the clip's mean pelvis → neck
  direction (y for the usual BVH).
* **Frontal plane**: spanned by the character's left ``L`` (the mean of the
  right → left hip and shoulder vectors, made orthogonal to up) and up, seen
  from the front: screen ``x = p · L`` (the character's left on the viewer's
  right), ``y = −p · up``.
* **Sagittal plane**: forward ``F = L × up`` and up; ``x = ±p · F``.
* **PCA plane** of a part: the plane through the two principal directions of
  its bone vectors over the whole clip (normal: the least-variance direction).
  Its vertical axis is up projected onto it (else the first principal
  direction), its horizontal axis points to the part's side (``L`` for a left
  part, ``−L`` for a right one; ``F`` when the plane holds no lateral direction).

A bone's frontal projection **degenerates** when, in more than
:data:`DEGENERATE_SHARE` of the frames (0: in any frame), it keeps less than
:data:`DEGENERATE_RATIO` of its length: it points at or away from the viewer (a
punch's forearm), where its 2D direction means little. With plane ``auto`` such bones take their part's PCA plane;
the others stay frontal.
"""

from __future__ import annotations

import numpy as np

__all__ = ["DEGENERATE_RATIO", "DEGENERATE_SHARE", "PLANES", "Frame", "clip_frame", "degenerates", "pca_axes"]

PLANES = ("auto", "frontal", "pca", "sagittal")
DEGENERATE_RATIO = 0.25
DEGENERATE_SHARE = 0.0


class Frame:
    """The clip's up ``(3,)``, left ``(3,)`` and forward ``(3,)`` unit vectors."""

    def __init__(self, up: np.ndarray, left: np.ndarray) -> None:
        self.up = up
        self.left = left
        self.forward = np.cross(left, up)

    def frontal(self) -> tuple[np.ndarray, np.ndarray]:
        """``(x axis, up axis)`` of the frontal plane."""
        return self.left, self.up

    def sagittal(self, side: str | None) -> tuple[np.ndarray, np.ndarray]:
        """``(x axis, up axis)`` of the sagittal plane, forward towards the part's side on screen."""
        return (-self.forward if side == "right" else self.forward), self.up


def _unit(v: np.ndarray) -> np.ndarray | None:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-9 else None


def clip_frame(joints: dict[str, np.ndarray]) -> Frame:
    """The :class:`Frame` of 3D joints (canonical name → ``(F, 3)``)."""
    up = np.array([0.0, 1.0, 0.0])
    if "pelvis" in joints and "neck" in joints:
        spine = (joints["neck"] - joints["pelvis"]).mean(axis=0)
        if np.linalg.norm(spine) > 1e-9:
            axis = int(np.argmax(np.abs(spine)))
            up = np.zeros(3)
            up[axis] = np.sign(spine[axis])
    lateral = np.zeros(3)
    for joint in ("hip", "shoulder"):
        a, b = joints.get(f"left_{joint}"), joints.get(f"right_{joint}")
        if a is not None and b is not None:
            lateral += (a - b).mean(axis=0)
    lateral -= lateral.dot(up) * up
    left = _unit(lateral)
    if left is None:  # no sides known: the usual BVH facing +z, left +x
        left = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.5 else np.array([0.0, 0.0, 1.0])
        left = _unit(left - left.dot(up) * up)
        assert left is not None
    return Frame(up, left)


def degenerates(vectors: np.ndarray, x: np.ndarray, y: np.ndarray) -> bool:
    """Whether ``(F, 3)`` bone vectors degenerate on the plane of axes ``x``, ``y`` (module docstring)."""
    length = np.linalg.norm(vectors, axis=1)
    projected = np.hypot(vectors @ x, vectors @ y)
    short = projected < DEGENERATE_RATIO * np.maximum(length, 1e-12)
    return bool(short.mean() > DEGENERATE_SHARE)


def pca_axes(vectors: np.ndarray, frame: Frame, side: str | None) -> tuple[np.ndarray, np.ndarray]:
    """``(x axis, up axis)`` of the PCA plane of ``(K, 3)`` bone vectors (module docstring)."""
    moment = vectors.T @ vectors
    _, eigvecs = np.linalg.eigh(moment)  # ascending
    normal = eigvecs[:, 0]
    v = _unit(frame.up - frame.up.dot(normal) * normal)
    if v is None:
        v = eigvecs[:, 2]
    h = np.cross(v, normal)
    toward = frame.left if side != "right" else -frame.left
    if abs(float(h @ frame.left)) < 0.2:  # no lateral direction in the plane: forward to the side
        toward = frame.forward if side != "right" else -frame.forward
    if float(h @ toward) < 0:
        h = -h
    return h, v
