"""Piecewise cubic Bézier trajectories: K segments over equal spans of clip time, C¹ joints.

Keypoint ``i`` follows a C¹ Bézier spline with control points
``P_0 … P_{3K}`` (``P_0`` the rest keypoint). Segment ``k`` uses
``P_{3k} … P_{3k+3}`` on ``u ∈ [k/K, (k+1)/K]``; every joint is C¹ because
``P_{3k+1} = 2 P_{3k} − P_{3k−1}`` (equal spans, so equal tangents mean equal
velocities). A looping spline also ends on the rest pose with the start's
velocity: ``P_{3K} = P_0`` and ``P_{3K−1} = 2 P_0 − P_1``.

The free points are therefore ``P_1, P_2, P_3`` and then ``P_{3k+2}, P_{3k+3}``
for every further segment: ``2K + 1`` of them (``2K − 1`` when looping, the last
segment's two inner points and its end being fixed by the closure). ``K = 1``
without looping is exactly one cubic Bézier (the paper).
"""

from __future__ import annotations

import torch
from torch import Tensor

from flexiclip.errors import FlexiClipError
from flexiclip.motion.bezier import bezier_basis

__all__ = ["free_point_count", "spline_control_points", "sample_bezier_spline"]


def free_point_count(segments: int, looping: bool) -> int:
    """Number of free control points per keypoint (``P_0`` excluded).

    ``3`` for one segment (looping or not: a single looping curve is played
    forward then backward, see :func:`flexiclip.motion.bezier.frame_times`),
    ``2K + 1`` for ``K ≥ 2`` open segments and ``2K − 1`` for ``K ≥ 2`` looping ones.
    Raises :class:`~flexiclip.errors.FlexiClipError` for ``K < 1``, naming the ``K`` it got.
    """
    if segments < 1:
        raise FlexiClipError(f"trajectory segments must be at least 1, got {segments}")
    if segments == 1:
        return 3
    return 2 * segments - 1 if looping else 2 * segments + 1


def spline_control_points(free: Tensor, segments: int, looping: bool) -> Tensor:
    """All control points of the C¹ spline from its free points, as offsets from ``P_0``.

    Parameters
    ----------
    free : Tensor
        ``(M, F, 2)`` free points relative to the rest keypoint,
        ``F = free_point_count(segments, looping)``.
    segments : int
        ``K ≥ 1``.
    looping : bool
        Close the spline C¹ on the rest pose (only for ``K ≥ 2``: one looping segment
        is the single cubic, ``[0, free]``, played forward then backward).

    Returns
    -------
    Tensor
        ``(M, 3K + 1, 2)`` offsets; ``[:, 0]`` is exactly zero.

    Raises
    ------
    ValueError
        If ``free`` is not ``(M, F, 2)``; the message gives the expected and the given shape.
    """
    count = free_point_count(segments, looping)
    if free.ndim != 3 or free.shape[1:] != (count, 2):
        raise ValueError(f"expected free points of shape (M, {count}, 2), got {tuple(free.shape)}")
    zero = torch.zeros_like(free[:, 0])
    points = [zero, free[:, 0], free[:, 1], free[:, 2]]
    nxt = 3
    last_open = segments if not looping or segments == 1 else segments - 1
    for _ in range(1, last_open):
        points.append(2.0 * points[-1] - points[-2])
        points.extend((free[:, nxt], free[:, nxt + 1]))
        nxt += 2
    if looping and segments > 1:
        points.append(2.0 * points[-1] - points[-2])
        points.extend((-points[1], zero))
    return torch.stack(points, dim=1)


def sample_bezier_spline(control: Tensor, u: Tensor) -> Tensor:
    """Points on piecewise cubic Bézier curves with equal parameter spans.

    Parameters
    ----------
    control : Tensor
        ``(M, 3K + 1, 2)`` control points of ``M`` splines of ``K`` segments.
    u : Tensor
        ``(N,)`` parameters in ``[0, 1]``; ``u`` lies on segment
        ``k = min(max(⌊K u⌋, 0), K − 1)`` at local parameter ``K u − k`` (so a ``u``
        outside ``[0, 1]`` extrapolates the first or the last segment's cubic).
        Cast to ``control``'s dtype and moved to its device first.

    Returns
    -------
    Tensor
        ``(N, M, 2)``, of ``control``'s dtype and device; at ``u = 0`` exactly
        ``control[:, 0]`` and at ``u = 1`` exactly ``control[:, -1]``.

    Raises
    ------
    ValueError
        If ``control`` is not ``(M, 3K + 1, 2)`` with ``K ≥ 1``; the message gives the
        shape it got.
    """
    if control.ndim != 3 or control.shape[2] != 2 or (control.shape[1] - 1) % 3 or control.shape[1] < 4:
        raise ValueError(f"expected control points of shape (M, 3K+1, 2), got {tuple(control.shape)}")
    k = (control.shape[1] - 1) // 3
    u = u.to(dtype=control.dtype, device=control.device)
    scaled = u * k
    seg = scaled.floor().clamp(0, k - 1)
    local = scaled - seg
    idx = 3 * seg.long()[:, None] + torch.arange(4, device=control.device)  # (N, 4)
    pts = control[:, idx]  # (M, N, 4, 2)
    basis = bezier_basis(local)  # (N, 4)
    # weighted sum (not a matmul): a zero weight contributes an exact zero
    return (basis[None, :, :, None] * pts).sum(dim=2).transpose(0, 1)
