"""AniClipart-style baseline motion: Bézier keypoint trajectories deformed by ARAP."""

from __future__ import annotations

import torch
from torch import nn

from flexiclip.deform.arap import ARAPDeformer
from flexiclip.motion.motion_model import MotionOutput
from flexiclip.motion.trajectory_mlp import BezierTrajectoryMLP


class ArapMotion(nn.Module):
    """Keypoint trajectories → ARAP-deformed meshes, the comparison baseline.

    Parameters
    ----------
    trajectory : BezierTrajectoryMLP
        Its ``keypoint_trajectories(num_frames)`` gives the ``(N, M, 2)`` targets.
    deformer : ARAPDeformer
        ``forward(targets (N, M, 2)) -> (N, V, 2)``.
    num_frames : int
        ``N``.
    """

    def __init__(self, trajectory: BezierTrajectoryMLP, deformer: ARAPDeformer, num_frames: int) -> None:
        super().__init__()
        self.trajectory = trajectory
        self.deformer = deformer
        self.num_frames = num_frames

    def forward(self) -> MotionOutput:
        keypoints = self.trajectory.keypoint_trajectories(self.num_frames)
        vertices = self.deformer(keypoints)
        return MotionOutput(
            keypoints=keypoints, vertices_spatial=vertices, jac_spatial=None, jac_temporal=None,
            jacobians=None, vertices=vertices,
        )


def bone_length_loss(keypoints: torch.Tensor, edges: torch.Tensor) -> torch.Tensor:
    """Mean squared relative change of skeleton bone lengths from frame 0.

    Parameters
    ----------
    keypoints : torch.Tensor
        ``(N, M, 2)`` keypoint trajectories (frame 0 is the rest pose).
    edges : torch.Tensor
        ``(E, 2)`` int64 skeleton edges.

    Returns
    -------
    torch.Tensor
        Scalar ``mean_t,e ((ℓ_t,e − ℓ_0,e) / ℓ_0,e)²``; 0 for ``E = 0`` (still attached to
        ``keypoints``' graph, with zero gradients). The rest lengths ``ℓ_0`` are a constant
        reference (detached: no gradient flows through frame 0's lengths) and at least
        ``1e-6`` px, so a zero-length bone at rest gives a large but finite loss.
    """
    if edges.numel() == 0:
        return keypoints.sum() * 0.0
    vec = keypoints[:, edges[:, 0]] - keypoints[:, edges[:, 1]]
    length = vec.norm(dim=-1)
    rest = length[:1].detach().clamp_min(1e-6)
    loss: torch.Tensor = (((length - rest) / rest) ** 2).mean()
    return loss
