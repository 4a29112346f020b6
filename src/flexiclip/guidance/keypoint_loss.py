"""The keypoint term of keyframes guidance: trajectory keypoints against the key poses."""

from __future__ import annotations

from torch import Tensor

__all__ = ["keypoint_loss"]


def keypoint_loss(keypoints: Tensor, targets: Tensor, size: int, weights: Tensor | None = None) -> Tensor:
    """Frame-weighted mean squared keypoint distance in normalised canvas units.

    Parameters
    ----------
    keypoints : Tensor
        ``(N, M, 2)`` keypoints of every frame (canvas px), differentiable.
    targets : Tensor
        ``(N, M, 2)`` interpolated key poses of every frame (canvas px).
    size : int
        Canvas size; distances are divided by ``size / 2`` (the canvas spans
        ``[-1, 1]``), so the weight does not depend on the resolution.

    Returns
    -------
    Tensor
        Scalar ``mean_t,i ‖p_t(i) − q_t(i)‖² / (size/2)²``.
    """
    if keypoints.shape != targets.shape or keypoints.ndim != 3 or keypoints.shape[-1] != 2:
        raise ValueError(f"keypoints {tuple(keypoints.shape)} and targets {tuple(targets.shape)} "
                         "must both be (N, M, 2)")
    diff = (keypoints - targets.to(dtype=keypoints.dtype, device=keypoints.device)) / (0.5 * size)
    per_frame = diff.square().sum(dim=-1).mean(dim=-1)  # (N,)
    if weights is None:
        return per_frame.mean()
    if weights.shape != per_frame.shape:
        raise ValueError(f"weights must be ({per_frame.shape[0]},), got {tuple(weights.shape)}")
    w = weights.to(dtype=per_frame.dtype, device=per_frame.device)
    return (w * per_frame).sum() / w.sum()
