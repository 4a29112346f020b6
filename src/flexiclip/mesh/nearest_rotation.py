"""Closest rotation to each 2×2 matrix (the rotation factor of its polar decomposition)."""

from __future__ import annotations

import torch
from torch import Tensor


def nearest_rotation(matrices: Tensor, eps: float = 1e-12) -> Tensor:
    """Rotation ``R`` minimising ``‖R − J‖_F`` for each 2×2 ``J``.

    For ``J = [[a, b], [c, d]]`` the minimiser is the rotation by
    ``θ = atan2(c − b, a + d)``; it is computed without trigonometry as the
    normalised vector ``(a + d, c − b)``, so it is smooth wherever that vector
    is non-zero (every matrix with positive determinant).

    Parameters
    ----------
    matrices : Tensor
        ``(..., 2, 2)`` matrices (e.g. per-face Jacobians).
    eps : float
        Guards the normalisation of a (degenerate) zero vector.

    Returns
    -------
    Tensor
        ``(..., 2, 2)`` rotations, same dtype and device.
    """
    # one unbind, not four selects: its gradient is one stack, where each select's is a zeroed
    # full-size tensor, added up (about 1 ms a step on a video's 43 584 Jacobians)
    a, b, c, d = matrices.flatten(-2).unbind(-1)
    cos, sin = a + d, c - b
    norm = torch.sqrt(cos * cos + sin * sin + eps)
    cos, sin = cos / norm, sin / norm
    return torch.stack([torch.stack([cos, -sin], -1), torch.stack([sin, cos], -1)], -2)
