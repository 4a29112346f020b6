"""Cubic Bézier trajectories for the keypoints (spatial posing, paper Sec. 3.2).

Keypoint ``i`` follows ``p_t(i) = Σ_j B_j(u_t) c_j(i)`` with the cubic Bernstein
basis ``B_j(u) = C(3, j) (1 − u)^(3−j) u^j`` and control points
``c(i) ∈ R^{4×2}`` in canvas pixels; ``c_0(i)`` is the rest keypoint, so frame 0
is the rest pose exactly.
"""

from __future__ import annotations

import torch
from torch import Tensor

from flexiclip.errors import FlexiClipError
from flexiclip.motion.clip_time import period_frames

__all__ = ["bezier_basis", "sample_bezier", "frame_times"]


def bezier_basis(u: Tensor) -> Tensor:
    """Cubic Bernstein basis at parameters ``u``.

    Parameters
    ----------
    u : Tensor
        ``(N,)`` curve parameters, normally in ``[0, 1]``.

    Returns
    -------
    Tensor
        ``(N, 4)`` with columns ``(1−u)³, 3(1−u)²u, 3(1−u)u², u³``. The rows sum
        to one (up to rounding); at ``u = 0`` the row is exactly ``(1, 0, 0, 0)``
        and at ``u = 1`` exactly ``(0, 0, 0, 1)``.

    Raises
    ------
    ValueError
        If ``u`` is not one-dimensional; the message gives the shape it got.
    """
    if u.ndim != 1:
        raise ValueError(f"bezier_basis expects u of shape (N,), got {tuple(u.shape)}")
    v = 1.0 - u
    return torch.stack((v * v * v, 3.0 * v * v * u, 3.0 * v * u * u, u * u * u), dim=-1)


def sample_bezier(control: Tensor, u: Tensor) -> Tensor:
    """Points on cubic Bézier curves.

    Parameters
    ----------
    control : Tensor
        ``(M, 4, 2)`` control points ``c_0 … c_3`` of ``M`` curves.
    u : Tensor
        ``(N,)`` curve parameters (see :func:`frame_times`); cast to ``control``'s
        dtype and moved to its device before the basis is evaluated.

    Returns
    -------
    Tensor
        ``(N, M, 2)``, of ``control``'s dtype and device, with
        ``out[t, i] = Σ_j B_j(u_t) control[i, j]``; wherever ``u_t = 0`` this is
        exactly ``control[:, 0]``.

    Raises
    ------
    ValueError
        If ``control`` is not ``(M, 4, 2)``; the message gives the shape it got.
    """
    if control.ndim != 3 or control.shape[1:] != (4, 2):
        raise ValueError(
            f"sample_bezier expects control points of shape (M, 4, 2), got {tuple(control.shape)}"
        )
    basis = bezier_basis(u.to(dtype=control.dtype, device=control.device))  # (N, 4)
    # Explicit weighted sum (not a matmul) so that a zero weight contributes an
    # exact zero and u = 0 reproduces c_0 bit for bit.
    b = basis[:, None, :, None]  # (N, 1, 4, 1)
    return (b * control[None]).sum(dim=2)


def frame_times(
    num_frames: int,
    looping: bool = False,
    dtype: torch.dtype | None = None,
    device: torch.device | str | None = None,
) -> Tensor:
    """Curve parameter ``u_t`` of every frame.

    Parameters
    ----------
    num_frames : int
        ``N ≥ 1`` frames.
    looping : bool
        ``False`` (default, the paper): ``u_t = t / (N − 1)``, one pass from the
        rest pose ``c_0`` to the end point ``c_3``.
        ``True`` (AniClipart-style loop): the curve is played forward and then
        backward over one period of ``N`` frames (:mod:`flexiclip.motion.clip_time`:
        frame ``N`` would be frame 0 again, so it is not written), a triangle wave
        ``u_t = 1 − |1 − 2 t / N|``. Then ``u_0 = 0``, ``u_t = u_{N−t}``
        (time-symmetric about the seam), the speed along ``u`` is constant, and the
        far end ``u = 1`` is reached exactly at frame ``N / 2`` when ``N`` is even.
    dtype, device
        Of the returned tensor (torch defaults when ``None``). The parameters are
        computed in float64 on ``device`` and then cast, so a float64 result is
        ``t / (N − 1)`` (or the triangle wave) correctly rounded.

    Returns
    -------
    Tensor
        ``(N,)`` parameters in ``[0, 1]``; ``N = 1`` gives ``[0]``.

    Raises
    ------
    FlexiClipError
        If ``num_frames < 1``; the message gives the number it got.
    """
    if num_frames < 1:
        raise FlexiClipError(f"num_frames must be at least 1, got {num_frames}")
    if num_frames == 1:
        return torch.zeros(1, dtype=dtype, device=device)
    t = torch.arange(num_frames, dtype=torch.float64, device=device)
    s = t / period_frames(num_frames, looping)
    u = 1.0 - (1.0 - 2.0 * s).abs() if looping else s
    return u.to(dtype=dtype if dtype is not None else torch.get_default_dtype())
