"""Features of the temporal module's tokens: each face's context and the time encoding."""

from __future__ import annotations

import math

import torch
from torch import Tensor

__all__ = ["face_context", "face_context_dim", "time_features"]


def face_context_dim(frequencies: int = 3) -> int:
    """Width ``C`` of :func:`face_context` with ``frequencies`` Fourier terms."""
    return 3 + 4 * frequencies


def face_context(
    rest_vertices: Tensor, faces: Tensor, size: float, frequencies: int = 3
) -> Tensor:
    """Per-face context features from the rest mesh.

    Parameters
    ----------
    rest_vertices : Tensor
        ``(V, 2)`` rest positions in canvas pixels.
    faces : Tensor
        ``(F, 3)`` vertex indices (int64).
    size : float
        Canvas size in pixels.
    frequencies : int
        Number ``K`` of Fourier frequencies of the centroid.

    Returns
    -------
    Tensor
        ``(F, 3 + 4K)``: the centroid normalised to ``[-1, 1]`` (2), its Fourier
        features ``sin(πk c), cos(πk c)`` for ``k = 1..K`` (4K), and the log of
        the face area relative to the mean face area (1; a zero-area face, and a
        zero mean, count as the dtype's ``tiny``, so the log is finite). Dtype and
        device of ``rest_vertices``.
    """
    if rest_vertices.ndim != 2 or rest_vertices.shape[1] != 2:
        raise ValueError(f"rest_vertices must be (V, 2), got {tuple(rest_vertices.shape)}")
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise ValueError(f"faces must be (F, 3), got {tuple(faces.shape)}")
    corners = rest_vertices[faces]  # (F, 3, 2)
    centroid = 2.0 * corners.mean(dim=1) / size - 1.0  # (F, 2)
    k = torch.arange(1, frequencies + 1, dtype=rest_vertices.dtype, device=rest_vertices.device)
    angles = math.pi * centroid[:, :, None] * k  # (F, 2, K)
    e1 = corners[:, 1] - corners[:, 0]
    e2 = corners[:, 2] - corners[:, 0]
    area = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).abs()
    tiny = torch.finfo(rest_vertices.dtype).tiny
    log_area = torch.log(area.clamp_min(tiny) / area.mean().clamp_min(tiny))
    return torch.cat(
        (centroid, angles.sin().flatten(1), angles.cos().flatten(1), log_area[:, None]), dim=1
    )


def time_features(tau: Tensor, frequencies: int) -> Tensor:
    """Time encoding ``(τ, sin 2πkτ, cos 2πkτ)_{k=1..K}``: ``(N,)`` → ``(N, 1 + 2K)``."""
    k = torch.arange(1, frequencies + 1, dtype=tau.dtype, device=tau.device)
    angles = 2.0 * math.pi * tau[:, None] * k
    return torch.cat((tau[:, None], angles.sin(), angles.cos()), dim=1)
