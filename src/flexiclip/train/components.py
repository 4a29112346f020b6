"""Building a run's components from its config (the only place that constructs them)."""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from flexiclip.clipart.clipart import Clipart
from flexiclip.deform.arap import ARAPDeformer
from flexiclip.deform.poisson_solver import DEFAULT_CONSTRAINT_WEIGHT, PoissonSolver
from flexiclip.errors import require_extra
from flexiclip.guidance.base import Guidance
from flexiclip.guidance.keyframes import (clamp_segments, interpolate_poses, key_frames, keyframes_json,
                                          load_keyframes, segments_for_keys)
from flexiclip.guidance.target import TargetGuidance, load_target_video
from flexiclip.hardware import resolve_device
from flexiclip.mesh.mesh import Mesh
from flexiclip.motion.arap_motion import ArapMotion
from flexiclip.motion.presets import available_motions
from flexiclip.motion.motion_model import MotionModel
from flexiclip.motion.temporal_correction import TemporalCorrection
from flexiclip.motion.trajectory_mlp import BezierTrajectoryMLP
from flexiclip.render.mesh_renderer import MeshRenderer
from flexiclip.render.render_config import RenderConfig
from flexiclip.train.config import RunConfig

log = logging.getLogger(__name__)


@dataclass
class Components:
    """Everything the trainer needs, built once per run."""

    clipart: Clipart
    mesh: Mesh
    motion: MotionModel | ArapMotion
    renderer: MeshRenderer
    guidance: Guidance
    device: torch.device
    uses_diffusion_prior: bool
    key_poses: KeyPoses | None = None
    keypoint_targets: torch.Tensor | None = None
    keypoint_weights: torch.Tensor | None = None


@dataclass
class KeyPoses:
    """Key poses of a keyframes or built-in-motion run (canvas px of the run)."""

    times: np.ndarray  # (K,)
    poses: np.ndarray  # (K, M, 2)
    loop: bool
    edges: np.ndarray | None = None  # (E, 2): in-betweens in joint-angle space
    retarget: dict | None = None  # a motion file's mapping (retarget.json)
    fitted: tuple[str | None, float] | None = None  # a built-in motion's (part, amplitude) as used

    def to_json(self, size: int) -> dict:
        """The keyframes JSON object (what ``keyframes.json`` in the run folder holds)."""
        return keyframes_json(self.times, self.poses, self.loop, size)

    def in_betweens(self, num_frames: int) -> np.ndarray:
        """``(N, M, 2)`` the pose of every frame (:func:`~flexiclip.guidance.keyframes.interpolate_poses`)."""
        return interpolate_poses(self.times, self.poses, num_frames, self.loop, self.edges)

    def frames(self, num_frames: int) -> np.ndarray:
        """The distinct frames the keys fall on (:func:`~flexiclip.guidance.keyframes.key_frames`)."""
        return np.unique(key_frames(self.times, num_frames, self.loop))


def resolve_key_poses(cfg: RunConfig, clipart: Clipart, mesh: Mesh | None = None) -> KeyPoses | None:
    """Key poses from ``cfg.keyframes`` or the built-in ``cfg.motion``
    (:func:`~flexiclip.train.motion_keys.motion_key_poses`; with ``mesh`` and
    ``cfg.motion_fit``, fitted to the figure by :func:`~flexiclip.train.motion_fit.fit_motion`);
    None for other guidance."""
    if cfg.guidance != "keyframes":
        return None
    if cfg.motion and cfg.motion not in available_motions():  # a motion file or bundled clip
        from flexiclip.train.motion_keys import clip_motion_key_poses

        times, poses, doc = clip_motion_key_poses(cfg.motion, clipart, frames=cfg.frames,
                                                  motion_range=cfg.motion_range, retarget_file=cfg.motion_retarget)
        return KeyPoses(times, poses, False, np.asarray(clipart.rig.edges, dtype=np.int64).reshape(-1, 2), doc)
    if cfg.motion and cfg.motion_fit and mesh is not None:
        from flexiclip.train.motion_fit import fit_motion

        fitted = fit_motion(cfg.motion, clipart, mesh, frames=cfg.frames, cycles=cfg.motion_cycles,
                            amplitude=cfg.motion_amplitude, part=cfg.motion_part)
        times, poses, loop = fitted.times, fitted.poses, fitted.loop
        used = (fitted.part, fitted.amplitude)
    elif cfg.motion:
        from flexiclip.train.motion_keys import motion_key_poses

        times, poses, loop = motion_key_poses(cfg.motion, clipart, frames=cfg.frames, cycles=cfg.motion_cycles,
                                              amplitude=cfg.motion_amplitude, part=cfg.motion_part)
        used = (cfg.motion_part, cfg.motion_amplitude)
    else:
        assert cfg.keyframes is not None  # RunConfig.validate: keyframes guidance has a file or a motion
        times, poses, loop = load_keyframes(Path(cfg.keyframes), clipart.rig.keypoints, clipart.size)
        used = None
    # looping trajectories (--looping) make the key poses periodic too: one time grid for both
    return KeyPoses(times, poses, loop or cfg.trajectory.looping,
                    np.asarray(clipart.rig.edges, dtype=np.int64).reshape(-1, 2), fitted=used)


#: Frames per spline segment of a target video's trajectories (no key poses to count).
FRAMES_PER_VIDEO_SEGMENT = 8


def trajectory_shape(cfg: RunConfig, key: KeyPoses | None) -> tuple[int, bool]:
    """Spline segments and looping of the run's trajectories.

    ``cfg.trajectory.segments`` when set; otherwise, for key poses,
    :func:`~flexiclip.guidance.keyframes.segments_for_keys` (and looping key poses
    then loop the trajectories too, even a single cubic); for a target video one segment
    per :data:`FRAMES_PER_VIDEO_SEGMENT` frames (at most two frames per segment): a
    single cubic cannot follow a video that goes out and back, say, and still ends
    where it should; and 1 (the paper) for the diffusion prior.
    """
    # one time grid (flexiclip.motion.clip_time): looping key poses loop the trajectories too
    looping = cfg.trajectory.looping or (key is not None and key.loop)
    if cfg.trajectory.segments is not None:
        return int(cfg.trajectory.segments), looping
    if key is None:
        if cfg.guidance == "target":
            k = round((cfg.frames - 1) / FRAMES_PER_VIDEO_SEGMENT)
            return clamp_segments(k, cfg.frames), looping
        return 1, looping
    return segments_for_keys(key.times, cfg.frames), looping


def load_clipart_for(cfg: RunConfig) -> Clipart:
    """Load the clipart with the rig options of ``cfg``."""
    return cfg.clipart_spec().load()


def build_motion(cfg: RunConfig, clipart: Clipart, mesh: Mesh, device: torch.device,
                 key: KeyPoses | None = None) -> MotionModel | ArapMotion:
    """The trainable motion model: Poisson + temporal (FlexiClip) or ARAP (baseline)."""
    torch.manual_seed(cfg.seed)
    keypoints = torch.as_tensor(clipart.rig.keypoints, dtype=torch.float32)
    segments, looping = trajectory_shape(cfg, key)
    trajectory = BezierTrajectoryMLP(keypoints, cfg.size, dataclasses.replace(cfg.trajectory, looping=looping),
                                     segments=segments)
    if cfg.deformer == "arap":
        deformer = ARAPDeformer(mesh)
        return ArapMotion(trajectory, deformer, cfg.frames).to(device)
    solver = PoissonSolver(mesh, DEFAULT_CONSTRAINT_WEIGHT if cfg.constraint_weight is None else cfg.constraint_weight)
    temporal = TemporalCorrection(cfg.temporal) if cfg.temporal.enabled else None
    rest = torch.as_tensor(mesh.vertices, dtype=torch.float32)
    faces = torch.as_tensor(mesh.faces, dtype=torch.int64)
    return MotionModel(solver, trajectory, temporal, rest, faces, cfg.frames, cfg.size,
                       posing_iterations=cfg.posing_iterations,
                       warm_iterations=cfg.warm_posing_iterations).to(device)


def build_guidance(cfg: RunConfig, clipart: Clipart, mesh: Mesh, renderer: MeshRenderer,
                   device: torch.device, frame_poses: np.ndarray | None = None) -> tuple[Guidance, bool]:
    """The prior: diffusers video SDS, a target video, or keyframes turned into one.

    ``frame_poses`` are the ``(N, M, 2)`` in-between key poses of keyframes guidance
    (:meth:`KeyPoses.in_betweens`); ``None`` resolves them from ``cfg``.
    """
    if cfg.guidance == "sds":
        require_extra(("diffusers", "transformers"), "diffusion", "the diffusion prior (--guidance sds)")
        from flexiclip.guidance.sds.components import resolve_dtype
        from flexiclip.guidance.sds.loading import load_text_to_video_components
        from flexiclip.guidance.sds.video_sds import VideoSDSGuidance

        # fp16 weights on CUDA by default (the UNet gets no gradient); fp32 on CPU
        default = torch.float16 if device.type == "cuda" else torch.float32
        dtype = resolve_dtype(cfg.sds.weights_dtype) if cfg.sds.weights_dtype else default
        parts = load_text_to_video_components(cfg.model, device=device, dtype=dtype)
        return VideoSDSGuidance(**parts, prompt=cfg.prompt, config=cfg.sds), True
    if cfg.guidance == "target":
        assert cfg.target is not None  # RunConfig.validate: target guidance has a target
        target = load_target_video(Path(cfg.target), renderer.size, cfg.frames)
    else:
        if frame_poses is None:
            key = resolve_key_poses(cfg, clipart, mesh)
            assert key is not None  # keyframes guidance
            frame_poses = key.in_betweens(cfg.frames)
        target = keyframes_target_video(frame_poses, mesh, renderer, device)
    return TargetGuidance(target.to(device), cfg.target_prior), False


@torch.no_grad()
def keyframes_target_video(frame_poses: np.ndarray, mesh: Mesh, renderer: MeshRenderer,
                           device: torch.device) -> torch.Tensor:
    """Render the ARAP-deformed ``(N, M, 2)`` in-between key poses → ``(N, 3, H, W)``."""
    arap = ARAPDeformer(mesh).to(device)
    verts = arap(torch.as_tensor(frame_poses, dtype=torch.float32, device=device))
    return renderer(verts).rgb


def training_render_config(cfg: RunConfig) -> RenderConfig:
    """The renderer options used while optimising: ``cfg.render`` at the coarse size.

    Offline priors (target, keyframes) optimise at ``min(render.size, train_size)``
    (coarse-to-fine: the export renders at ``render.size``); the diffusion prior
    keeps the full size, which its VAE expects.
    """
    coarse = cfg.train_size
    if cfg.guidance == "sds" or not coarse or coarse >= cfg.render.size:
        return cfg.render
    return dataclasses.replace(cfg.render, size=int(coarse))


def build_components(cfg: RunConfig, clipart: Clipart | None = None, mesh: Mesh | None = None) -> Components:
    """Load the clipart (unless given), mesh it (unless given) and build motion, renderer and guidance.

    ``cfg`` is validated and resolved first (:meth:`RunConfig.resolve`): a ``motion``
    builds keyframes guidance, ``auto`` picks the device. A given ``mesh`` must be the one
    :func:`~flexiclip.mesh.build_mesh.build_mesh` makes of ``clipart`` with ``cfg.mesh``
    (:class:`~flexiclip.train.early_build.EarlyBuild` built both in the helper process).
    """
    cfg = cfg.resolve()
    device = resolve_device(cfg.device)
    if clipart is None:
        clipart, mesh = load_clipart_for(cfg), None
    if mesh is None:
        from flexiclip.mesh.build_mesh import build_mesh  # here: a process handed its mesh never needs it

        mesh = build_mesh(clipart, cfg.mesh)
    renderer = MeshRenderer.from_clipart(clipart, mesh, training_render_config(cfg)).to(device)
    key = resolve_key_poses(cfg, clipart, mesh)
    motion = build_motion(cfg, clipart, mesh, device, key)
    frame_poses = None if key is None else key.in_betweens(cfg.frames)
    guidance, diffusion = build_guidance(cfg, clipart, mesh, renderer, device, frame_poses)
    targets = weights = None
    if key is not None:
        targets = torch.as_tensor(frame_poses, dtype=torch.float32, device=device)
        frames = torch.as_tensor(key.frames(cfg.frames), device=device)
        weights = torch.ones(cfg.frames, dtype=torch.float32, device=device)
        weights[frames] += cfg.optim.key_frame_weight
        if cfg.optim.pin_key_poses and cfg.frames > 1:  # the curves pass through the key poses
            pinned = motion.trajectory.pin(frames, targets[frames], cfg.frames)
            log.info("key poses %s at frames %s", "pinned" if pinned else "not pinned (too few segments)",
                     frames.tolist())
        if cfg.optim.fit_key_poses:  # warm start: the curves begin at the fit of the key poses
            motion.trajectory.fit_to(targets, weights)
        if cfg.optim.keypoint_weight <= 0:
            targets = weights = None
    log.info("mesh: %d faces, %d vertices; %d keypoints", mesh.num_faces, mesh.num_vertices,
             clipart.rig.num_keypoints)
    return Components(clipart, mesh, motion, renderer, guidance, device, diffusion, key, targets, weights)

