"""Where the solver's handles go for given keypoints: translated, or turned with their bone."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["handle_targets"]

Array = Any  # np.ndarray or torch.Tensor: only arithmetic and indexing are used


def _const(like: Array, value: np.ndarray) -> Array:
    """``value`` as a constant beside ``like`` (a torch tensor on its device and dtype, or numpy)."""
    return like.new_tensor(value) if hasattr(like, "new_tensor") else value


def _bone_end(points: Array, parent: np.ndarray) -> Array:
    """``(..., C, 2)`` mean of the parent keypoints of each handle (``-1`` entries left out)."""
    valid = parent >= 0
    weight = valid / np.maximum(valid.sum(axis=1, keepdims=True), 1)  # (C, 2)
    first = points[..., np.where(valid[:, 0], parent[:, 0], 0), :]
    second = points[..., np.where(valid[:, 1], parent[:, 1], 0), :]
    return first * _const(points, weight[:, :1]) + second * _const(points, weight[:, 1:])


def handle_targets(keypoints: Array, rest_keypoints: np.ndarray, handle_keypoint: np.ndarray,
                   handle_offset: np.ndarray, handle_parent: np.ndarray) -> Array:
    """Handle targets ``(..., C, 2)`` for keypoints ``(..., M, 2)``.

    A handle follows its keypoint ``k`` at its rest ``offset``; a handle with a parent
    (``handle_parent`` row not all ``-1``) turns that offset with the bone from the
    parent point ``p`` (the mean of its parent keypoints) to ``k``:
    ``target = x_k + R offset`` with ``R`` the rotation taking the rest bone
    ``k₀ − p₀`` to the posed one. So the region beyond a chain's last keypoint (a hand,
    a fin, the top of a head) turns rigidly with its bone instead of stretching.
    Differentiable when ``keypoints`` is a torch tensor; at the rest keypoints every
    target is its rest position.

    Parameters
    ----------
    keypoints : np.ndarray or torch.Tensor
        ``(..., M, 2)``.
    rest_keypoints : np.ndarray
        ``(M, 2)``.
    handle_keypoint : np.ndarray
        ``(C,)`` int.
    handle_offset : np.ndarray
        ``(C, 2)`` rest offsets from the keypoint.
    handle_parent : np.ndarray
        ``(C, 2)`` int, ``-1`` where unused.

    Returns
    -------
    np.ndarray or torch.Tensor
        ``(..., C, 2)``, the type of ``keypoints``.
    """
    hk = np.asarray(handle_keypoint, dtype=np.int64)
    parent = np.asarray(handle_parent, dtype=np.int64).reshape(-1, 2)
    offset = _const(keypoints, np.asarray(handle_offset, dtype=np.float64))
    base = keypoints[..., hk, :] + offset
    turning = (parent >= 0).any(axis=1)
    if not turning.any():
        return base
    rows = np.flatnonzero(turning)
    rest = np.asarray(rest_keypoints, dtype=np.float64)
    r = rest[hk[rows]] - _bone_end(rest, parent[rows])  # (T, 2) rest bones
    b = keypoints[..., hk[rows], :] - _bone_end(keypoints, parent[rows])
    r = _const(keypoints, r)
    dot = b[..., 0] * r[:, 0] + b[..., 1] * r[:, 1]
    cross = r[:, 0] * b[..., 1] - r[:, 1] * b[..., 0]
    norm = ((dot**2 + cross**2) ** 0.5) + 1e-12
    cos, sin = dot / norm, cross / norm
    o = offset[rows]
    tx = cos * o[:, 0] - sin * o[:, 1]
    ty = sin * o[:, 0] + cos * o[:, 1]
    moved = keypoints[..., hk[rows], :]
    out_x = base[..., 0] * 1.0
    out_y = base[..., 1] * 1.0
    if hasattr(keypoints, "new_tensor"):
        import torch

        index = torch.as_tensor(rows, device=keypoints.device)
        out_x = out_x.index_copy(-1, index, moved[..., 0] + tx)
        out_y = out_y.index_copy(-1, index, moved[..., 1] + ty)
        return torch.stack([out_x, out_y], dim=-1)
    out_x[..., rows] = moved[..., 0] + tx
    out_y[..., rows] = moved[..., 1] + ty
    return np.stack([out_x, out_y], axis=-1)
