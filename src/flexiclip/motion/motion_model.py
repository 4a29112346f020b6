"""The posing chain: Bézier keypoints → spatial posing → temporal correction → vertices.

For every frame ``t`` (paper Secs. 3.2–3.3)::

    p_t    = Σ_j B_j(u_t) c_j                  keypoints on their Bézier curves
    V^P_t  = g(J0, K, p_t)                     spatial posing (J0 = I)
    J^P_t  = ∇ V^P_t                           spatial Jacobians
    J^R    = TemporalCorrection(J^P, ctx)      pfODE, J^R_0 = 0
    J_t    = J^P_t + J^R_t
    V_t    = g(J_t, K, p_t)                    final vertices

Without a temporal module (or with ``config.enabled = False``, the paper's
"w/o temporal Jacobian" ablation) ``J^R = 0``, ``J_t = J^P_t`` and ``V_t = V^P_t``
exactly: the second solve is skipped. (With the module enabled, even a zero
correction gives ``g(∇V^P_t, K, p_t)``, which differs from ``V^P_t`` by the
small handle residual of the soft constraints.) With a looping trajectory
(forward, then backward over one period of ``N`` frames) ``J^R_t = J^R_{min(t, N-t)}``,
so the whole clip is time-symmetric about the seam and its frame ``N`` (not written)
would be its first.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn

from flexiclip.deform.poisson_solver import PoissonSolver
from flexiclip.errors import FlexiClipError
from flexiclip.mesh.jacobians import jacobians, rest_edge_inverse
from flexiclip.mesh.nearest_rotation import nearest_rotation
from flexiclip.motion.temporal_correction import TemporalCorrection, face_context
from flexiclip.motion.trajectory_mlp import BezierTrajectoryMLP

__all__ = ["MotionOutput", "MotionModel"]


@dataclass(frozen=True)
class MotionOutput:
    """Everything the posing chain produced for one clip.

    Attributes
    ----------
    keypoints : Tensor
        ``(N, M, 2)`` keypoint positions ``p_t`` in canvas pixels.
    vertices_spatial : Tensor
        ``(N, V, 2)`` spatially posed vertices ``V^P_t``.
    jac_spatial : Tensor or None
        ``(N, F, 2, 2)`` spatial Jacobians ``J^P_t`` (None for the ARAP baseline).
    jac_temporal : Tensor or None
        ``(N, F, 2, 2)`` temporal Jacobians ``J^R_t`` (zeros without temporal;
        None for the ARAP baseline).
    jacobians : Tensor or None
        ``(N, F, 2, 2)`` total Jacobians ``J_t = J^P_t + J^R_t`` (None for ARAP).
    vertices : Tensor
        ``(N, V, 2)`` final vertices ``V_t``.
    """

    keypoints: Tensor
    vertices_spatial: Tensor
    jac_spatial: Tensor | None
    jac_temporal: Tensor | None
    jacobians: Tensor | None
    vertices: Tensor


class MotionModel(nn.Module):
    """Differentiable chain from the trajectory parameters to the mesh of every frame.

    Parameters
    ----------
    solver : PoissonSolver
        Prefactored ``g(J, K, T)`` of the rest mesh.
    trajectory : BezierTrajectoryMLP
        Keypoint curves; its keypoints should be the rest keypoints
        ``V0[keypoint_ids]`` so that frame 0 is the rest pose.
    temporal : TemporalCorrection | None
        The pfODE correction, or ``None`` for the "w/o temporal Jacobian" ablation.
    rest_vertices : Tensor
        ``(V, 2)`` rest vertices ``V0`` in canvas pixels.
    faces : Tensor
        ``(F, 3)`` int64 faces of the rest mesh.
    num_frames : int
        ``N``, frames per clip.
    size : int
        Canvas size in pixels (normalises the face context).
    posing_iterations : int
        Rotation-aware spatial posing. ``0`` is the paper: ``V^P = g(J0, K, p)``
        with ``J0 = I``, which cannot rotate a limb (a raised arm keeps its rest
        orientation and shears into a sliver). Each iteration re-solves with the
        nearest rotations of the current Jacobians, ``V^P ← g(R(∇V^P), K, p)``
        (the local/global step of ARAP, reusing the same prefactored solve).
    warm_iterations : int
        Posing iterations when warm-started. After each call the nearest
        rotations of the final ``J^P`` are kept (detached, see
        :attr:`warm_rotations`); the next call starts from them instead of
        ``J0 = I`` and runs only ``warm_iterations`` re-solves. In an
        optimisation the pose changes little between steps, so this converges to
        the same rotation-aware pose over the steps at a fraction of the solves.
        ``None`` (default) or a value ``>= posing_iterations`` never warm-starts;
        the first call (and any call after :meth:`reset_warm_start`) is cold.

    Raises
    ------
    FlexiClipError
        If the pieces disagree (vertex, face or keypoint counts) or ``num_frames < 1``.
    """

    # buffers (registered in __init__)
    faces: Tensor
    rest_vertices: Tensor
    rest_inverse: Tensor
    context: Tensor

    def __init__(
        self,
        solver: PoissonSolver,
        trajectory: BezierTrajectoryMLP,
        temporal: TemporalCorrection | None,
        rest_vertices: Tensor,
        faces: Tensor,
        num_frames: int,
        size: int,
        posing_iterations: int = 0,
        warm_iterations: int | None = None,
    ) -> None:
        super().__init__()
        if posing_iterations < 0:
            raise FlexiClipError(f"posing_iterations must be >= 0, got {posing_iterations}")
        self.posing_iterations = int(posing_iterations)
        if warm_iterations is not None and warm_iterations < 0:
            raise FlexiClipError(f"warm_iterations must be >= 0, got {warm_iterations}")
        self.warm_iterations = None if warm_iterations is None else int(warm_iterations)
        #: ``(N, F, 2, 2)`` rotations the next call's posing starts from (None: cold start).
        self.warm_rotations: Tensor | None = None
        if num_frames < 1:
            raise FlexiClipError(f"num_frames must be at least 1, got {num_frames}")
        if rest_vertices.ndim != 2 or rest_vertices.shape != (solver.num_vertices, 2):
            raise FlexiClipError(
                f"rest_vertices {tuple(rest_vertices.shape)} do not match the solver's mesh "
                f"({solver.num_vertices} vertices); build both from the same mesh"
            )
        if faces.ndim != 2 or faces.shape != (solver.num_faces, 3):
            raise FlexiClipError(
                f"faces {tuple(faces.shape)} do not match the solver's mesh "
                f"({solver.num_faces} faces); build both from the same mesh"
            )
        if trajectory.num_keypoints != solver.num_keypoints:
            raise FlexiClipError(
                f"trajectory has {trajectory.num_keypoints} keypoints but the mesh has "
                f"{solver.num_keypoints}; build both from the same rig"
            )
        self.solver = solver
        self.trajectory = trajectory
        self.temporal = temporal
        self.num_frames = int(num_frames)
        self.size = int(size)
        faces = faces.to(device=rest_vertices.device, dtype=torch.long)
        self.register_buffer("faces", faces)
        self.register_buffer("rest_vertices", rest_vertices.detach().clone())
        self.register_buffer("rest_inverse", rest_edge_inverse(rest_vertices.detach(), faces))
        context = None
        if temporal is not None:
            context = face_context(
                rest_vertices.detach(), faces, size, temporal.config.context_frequencies
            )
            if context.shape[1] != temporal.context_dim:
                raise FlexiClipError(
                    f"temporal module expects a {temporal.context_dim}-wide face context, "
                    f"face_context gives {context.shape[1]}; use the default context_dim"
                )
        self.register_buffer("context", context)

    def reset_warm_start(self) -> None:
        """Forget the kept rotations: the next call poses from ``J0 = I``."""
        self.warm_rotations = None

    @property
    def temporal_enabled(self) -> bool:
        """Whether the temporal correction runs (``False``: the ablation)."""
        return self.temporal is not None and self.temporal.config.enabled

    def forward(self, num_frames: int | None = None) -> MotionOutput:
        """Run the chain for every frame.

        Parameters
        ----------
        num_frames : int | None
            Frames to produce; ``None`` means the ``num_frames`` given at
            construction.

        Returns
        -------
        MotionOutput
            All intermediate and final tensors, in the trajectory's dtype and
            device; differentiable w.r.t. the trajectory and temporal parameters.
        """
        n = self.num_frames if num_frames is None else int(num_frames)
        keypoints = self.trajectory.keypoint_trajectories(n)  # (N, M, 2)
        dtype, device = keypoints.dtype, keypoints.device
        rest_jac = self.solver.rest_jacobians(dtype=dtype, device=device)
        num_faces = rest_jac.shape[0]
        start, iterations = rest_jac.expand(n, num_faces, 2, 2), self.posing_iterations
        warm = self.warm_rotations
        if (self.warm_iterations is not None and self.warm_iterations < iterations and warm is not None
                and warm.shape == start.shape and warm.dtype == dtype and warm.device == device):
            start, iterations = warm, self.warm_iterations
        vertices_spatial = self.solver.solve(start, keypoints)  # (N, V, 2)
        jac_spatial = jacobians(vertices_spatial, self.rest_inverse, self.faces)  # (N, F, 2, 2)
        for _ in range(iterations):
            vertices_spatial = self.solver.solve(nearest_rotation(jac_spatial), keypoints)
            jac_spatial = jacobians(vertices_spatial, self.rest_inverse, self.faces)
        if self.warm_iterations is not None and self.posing_iterations > 0:
            self.warm_rotations = nearest_rotation(jac_spatial.detach())
        if self.temporal is None or not self.temporal.config.enabled:
            return MotionOutput(
                keypoints=keypoints,
                vertices_spatial=vertices_spatial,
                jac_spatial=jac_spatial,
                jac_temporal=torch.zeros_like(jac_spatial),
                jacobians=jac_spatial,
                vertices=vertices_spatial,
            )
        context = self.context.to(dtype=jac_spatial.dtype)
        jac_temporal = self.temporal(jac_spatial, context)
        if self.trajectory.config.looping:
            # the loop plays the curve forward then backward (u_t = u_{N-t}): so does the
            # correction, and frame N (the next period's frame 0) would be the first one exactly
            t = torch.arange(n, device=device)
            jac_temporal = jac_temporal.index_select(0, torch.minimum(t, n - t))
        total = jac_spatial + jac_temporal
        vertices = self.solver.solve(total, keypoints)
        return MotionOutput(
            keypoints=keypoints,
            vertices_spatial=vertices_spatial,
            jac_spatial=jac_spatial,
            jac_temporal=jac_temporal,
            jacobians=total,
            vertices=vertices,
        )
