"""The run configuration: one dataclass tree, saved as ``config.yaml`` with every run.

Each component owns its config dataclass (``MeshConfig``, ``TrajectoryConfig``,
``TemporalConfig``, ``RenderConfig``, ``SDSConfig``, ``TargetConfig``,
``AugmentConfig``); :class:`RunConfig` gathers them with the run's own options.
The command line, the batch's jobs and the web app map onto these fields through
:meth:`RunConfig.from_options`; ``size`` also sets ``render.size``.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from flexiclip.errors import InputError
from flexiclip.export.background import parse_background
from flexiclip.hardware import DEVICES, resolve_device
from flexiclip.guidance.augment import AugmentConfig
from flexiclip.guidance.flow_loss import FLOW_JACOBIAN_WEIGHT, FLOW_WEIGHT
from flexiclip.guidance.sds.video_sds import SDSConfig
from flexiclip.guidance.target import TargetConfig
from flexiclip.mesh.mesh_config import MeshConfig
from flexiclip.mocap.library import check_motion_file
from flexiclip.motion.presets import available_motions
from flexiclip.motion.presets.parts import parse_part
from flexiclip.motion.temporal_correction import TemporalConfig
from flexiclip.motion.trajectory_mlp import TrajectoryConfig
from flexiclip.render.render_config import RenderConfig
from flexiclip.train.early_build import ClipartSpec
from flexiclip.train.options import apply_options

DEFAULT_MODEL = "ali-vilab/text-to-video-ms-1.7b"


@dataclass
class OptimConfig:
    """Optimiser and loss weights.

    Attributes
    ----------
    steps : int
        Optimisation steps (the paper: up to 700).
    lr : float
        Adam learning rate of the Bézier trajectory MLP. The paper's 0.5 suits
        control points optimised directly; an MLP producing them needs a far
        smaller rate (AniClipart uses 0.005 with warm-up), which is what converges.
    lr_temporal : float
        Adam learning rate of the temporal-correction module. Kept small: with
        the earlier raw-score flow term, 1e-3 made a rotation fit 3x worse (err
        5.8 vs 1.9 at 64 px); with the current flow term it changes little for
        full FlexiClip and raises GD 2-3x without the flow loss
        (benchmarks/README.md).
    warmup_steps : int
        Linear learning-rate warm-up from 0.
    flow_weight : float
        λ of ``L_SDS + λ·L_flow`` (the paper: 15).
    use_flow : bool
        ``False`` is the paper's "w/o flow-matching loss" ablation.
    flow_jacobian_weight : float
        Weight of ``‖J − J^P‖²`` inside ``L_flow`` (``L_flow = score term + w·‖J − J^P‖²``;
        the paper adds the two with ``w = 1``, the default). Lower values let the
        temporal correction grow; see ``python -m benchmarks.studies.temporal_study``.
    bone_weight : float
        Weight of the skeleton bone-length loss of the ARAP baseline (unused for Poisson).
    grad_clip : float
        Gradient-norm clip (0 disables).
    checkpoint_every : int
        Steps between atomic checkpoints (``checkpoint.pt``).
    keypoint_weight : float
        Weight of the keypoint term of keyframes / motion guidance (trajectory
        keypoints of every frame against the interpolated key poses, squared
        distance in normalised canvas units). On by default, so that key poses
        are reached rather than only approached through pixels; 0 turns it off
        (only the ARAP-rendered target video guides).
    key_frame_weight : float
        Extra weight of the key frames (``round(t (N − 1))`` of every key,
        ``round(t N) mod N`` in a loop) in the keypoint term and in the warm start: each key frame counts ``1 +
        key_frame_weight`` times an in-between frame (default 4), so the key poses
        themselves are met most closely.
    fit_key_poses : bool
        Warm start for key poses (default ``True``): before the first step the
        trajectory MLP's last bias is shifted so that the curves are the weighted
        least-squares fit of the interpolated key poses
        (:meth:`~flexiclip.motion.trajectory_mlp.BezierTrajectoryMLP.fit_to`); the
        optimisation then refines a motion that is already there instead of
        growing it from the rest pose. ``False``: start at the rest pose.
    pin_key_poses : bool
        Key poses are constraints (default ``True``): the trajectories pass exactly
        through every key pose at its frame, by an affine projection of the MLP's
        control points
        (:meth:`~flexiclip.motion.trajectory_mlp.BezierTrajectoryMLP.pin`); the
        pixel and keypoint terms shape everything else. Skipped (soft keypoint
        term only) when the curves could then not move at all, e.g. one cubic
        segment (``--segments 1``) through many keys.
    plateau_patience : int or None
        Early stop: end the run when the total loss has not improved by
        ``plateau_tolerance`` (relative) for this many steps (0 = never stop early;
        the progress bar and ``log.jsonl`` say when it stopped). ``None`` (default):
        4 steps of the raw loss for the offline priors, 40 steps of the smoothed loss
        for the diffusion prior; runs that start from the rest pose never stop before
        the warm-up ends (:mod:`flexiclip.train.plateau`).
    plateau_tolerance : float
        Relative improvement of the smoothed loss that counts as progress.
    """

    steps: int = 700
    lr: float = 0.005
    lr_temporal: float = 1e-4
    warmup_steps: int = 50
    flow_weight: float = FLOW_WEIGHT
    use_flow: bool = True
    flow_jacobian_weight: float = FLOW_JACOBIAN_WEIGHT
    bone_weight: float = 1.0
    grad_clip: float = 1.0
    checkpoint_every: int = 50
    keypoint_weight: float = 200.0
    key_frame_weight: float = 4.0
    fit_key_poses: bool = True
    pin_key_poses: bool = True
    plateau_patience: int | None = None
    plateau_tolerance: float = 0.01


@dataclass
class RunConfig:
    """Everything a run depends on; ``config.yaml`` in the run folder.

    Attributes
    ----------
    clipart : str
        Path of the input clipart.
    prompt : str
        Text prompt (used by the diffusion prior and the X-CLIP metric).
    out : str
        Run folder.
    size, frames, fps : int
        Canvas size in px (square), number of frames, playback rate.
    seed : int
        Seeds parameters, noise draws and augmentation; CPU reruns are bit-identical.
    device : str
        ``auto`` (CUDA when available), ``cpu`` or ``cuda``.
    guidance : str
        ``sds`` (diffusers text-to-video prior), ``target`` (Gaussian around a
        target video) or ``keyframes`` (target video made from key poses by ARAP).
    model : str
        Hub id, local folder or ``tiny-random`` for ``sds``.
    target, keyframes : str or None
        Target video / frame folder, keyframes JSON.
    deformer : str
        ``poisson`` (FlexiClip) or ``arap`` (AniClipart-style baseline).
    constraint_weight : float or None
        Keypoint constraint weight of the Poisson solve (None: the solver's default).
    posing_iterations : int
        Rotation-aware spatial posing (see ``MotionModel``): 0 is the paper's
        ``V^P = g(I, K, p)``, which shears a rotating limb into a sliver; each
        iteration re-solves with the nearest rotations of ``∇V^P``.
    keypoints, skeleton, layers, rig : str or None
        Rig files (see ``flexiclip prepare``); ``auto_rig`` builds one instead.
    max_svg_mb, max_path_commands : float, int
        Limits on the input SVG (larger files are refused).
    render : RenderConfig
        Renderer used while optimising (supersample 1: the prior sees 256² frames,
        and it is ~4x cheaper than supersample 2).
    export_supersample : int
        Supersampling of the exported frames (2 matches resvg to < 1.5/255).
    hq_scale : int
        If > 0 (vector cliparts), also write ``animation_hq.mp4`` rasterised from the
        vector frames at ``hq_scale × size`` px (``--hq-scale``); 0: none.
    motion : str or None
        Built-in motion (``flexiclip.motion.presets``), bundled clip or motion file
        (``flexiclip.mocap``); implies keyframes guidance with key poses built from the rig.
    motion_range, motion_retarget : str or None
        A motion file's ``START:END`` seconds, and its retarget file (overrides).
    motion_cycles, motion_amplitude : float
        Repetitions (waves, steps, flaps ...) and size of the built-in motion.
    motion_part : str or None
        The body part the built-in motion moves (``"left arm"``, ``"tail"``);
        ``None`` lets the motion choose.
    motion_fit : bool
        Where a preview shows the built-in motion would stretch the drawing past 2×, move
        another part or less (``flexiclip.train.motion_fit``); ``--no-motion-fit``: off.
    train_size : int or None
        Coarse-to-fine: optimise the offline priors at ``min(size, train_size)`` px and
        export at ``size`` (the motion is in canvas px; 128² keeps the error at 256² for
        4x fewer pixels). ``None``: at ``size``; the diffusion prior always is.
    warm_posing_iterations : int or None
        Posing iterations per step once warm-started from the previous step's
        rotations (see ``MotionModel``); the first step runs all
        ``posing_iterations``. ``None``: every step starts from ``J0 = I``.
    unfold_flips : bool
        With rotation-aware posing (``posing_iterations > 0``, Poisson), refine the exported
        meshes where a triangle folded (``flexiclip.deform.flip_free_refine``).
    background : str
        ``--background`` of the GIF and MP4 (``flexiclip.export.background``): ``transparent``
        (default), ``transparent:#RRGGBB`` (matte), ``white`` or ``#RRGGBB``.
    fit : bool
        ``--fit``: scale the clip's extent over all frames (plus a margin) to fill the
        canvas (``flexiclip.render.canvas_fit.content_fit``); default off.
    """

    clipart: str = ""
    prompt: str = ""
    out: str = "runs/out"
    size: int = 256
    frames: int = 24
    fps: int = 10
    seed: int = 0
    device: str = "auto"
    guidance: str = "sds"
    model: str = DEFAULT_MODEL
    target: str | None = None
    keyframes: str | None = None
    deformer: str = "poisson"
    constraint_weight: float | None = None
    posing_iterations: int = 5
    keypoints: str | None = None
    skeleton: str | None = None
    layers: str | None = None
    rig: str | None = None
    auto_rig: bool = False
    max_svg_mb: float = 20.0
    max_path_commands: int = 200_000
    optim: OptimConfig = field(default_factory=OptimConfig)
    mesh: MeshConfig = field(default_factory=MeshConfig)
    trajectory: TrajectoryConfig = field(default_factory=TrajectoryConfig)
    temporal: TemporalConfig = field(default_factory=TemporalConfig)
    render: RenderConfig = field(default_factory=lambda: RenderConfig(supersample=1))
    export_supersample: int = 2
    hq_scale: int = 0
    train_size: int | None = 128
    warm_posing_iterations: int | None = 1
    unfold_flips: bool = True
    sds: SDSConfig = field(default_factory=SDSConfig)
    target_prior: TargetConfig = field(default_factory=TargetConfig)
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    motion: str | None = None
    motion_cycles: float = 1.0
    motion_amplitude: float = 1.0
    motion_part: str | None = None
    motion_fit: bool = True
    motion_range: str | None = None
    motion_retarget: str | None = None
    background: str = "transparent"
    fit: bool = False

    def __setattr__(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)
        if name in ("size", "render") and "size" in self.__dict__ and "render" in self.__dict__:
            if self.render.size != self.size:  # render.size is derived from size (a copy: no shared config changes)
                object.__setattr__(self, "render", dataclasses.replace(self.render, size=self.size))

    @classmethod
    def from_options(cls, options: Mapping[str, Any]) -> RunConfig:
        """A config from ``flexiclip animate``'s options (:mod:`flexiclip.train.options`).

        Parameters
        ----------
        options : mapping
            Option dest name → value, e.g. ``{"clipart": "pip.svg", "out": "runs/pip",
            "motion": "wave", "frames": 16}``; options left out (or ``None``) keep the
            defaults. Without ``guidance``, ``keyframes`` implies keyframes guidance and
            ``target`` target guidance (as ``motion`` does at :meth:`resolve`). Nothing is
            checked but the names: call :meth:`validate`.

        Raises
        ------
        InputError
            A name that is not an option of ``flexiclip animate``.
        """
        cfg = cls()
        apply_options(cfg, options)
        if options.get("guidance") is None and (options.get("keyframes") or options.get("target")):
            cfg.guidance = "keyframes" if options.get("keyframes") else "target"
        return cfg

    @property
    def implied_guidance(self) -> str:
        """``guidance``, or ``keyframes`` where a built-in ``motion`` leaves it at ``sds``."""
        return "keyframes" if self.guidance == "sds" and self.motion else self.guidance

    def validate(self) -> None:
        """Raise :class:`InputError` for inconsistent options; changes nothing.

        ``motion`` implies keyframes guidance where ``guidance`` is left at ``sds``
        (:meth:`resolve` sets it, :attr:`implied_guidance`); a ``target`` or ``keyframes``
        that the guidance would not use is an error.
        """
        guidance = self.implied_guidance
        if self.motion:
            if guidance != "keyframes" or self.keyframes or self.target:
                raise InputError("--motion builds its own key poses; drop --keyframes / --target / --guidance target")
            if not (self.motion_cycles > 0 and self.motion_amplitude > 0):
                raise InputError("--cycles and --amplitude must be positive")
            if self.motion_part is not None:
                parse_part(self.motion_part)
        elif self.motion_part is not None:
            raise InputError("--part chooses what a built-in motion moves: give it with --motion NAME")
        if self.target and self.keyframes:
            raise InputError("--target and --keyframes are two different priors; give one of them")
        if (self.target and guidance != "target") or (self.keyframes and guidance != "keyframes"):
            given = "--target" if self.target else "--keyframes"
            raise InputError(f"{given} has no use with --guidance {guidance}; drop it or use --guidance "
                             f"{'target' if self.target else 'keyframes'}")
        if guidance == "sds" and not self.prompt.strip():
            raise InputError("--prompt is required with --guidance sds")
        if self.trajectory.segments is not None and self.trajectory.segments < 1:
            raise InputError(f"--segments must be at least 1, got {self.trajectory.segments}")
        if self.guidance not in ("sds", "target", "keyframes"):
            raise InputError(f"--guidance must be sds, target or keyframes, not {self.guidance!r}")
        if self.guidance == "target" and not self.target:
            raise InputError("--guidance target needs --target VIDEO_OR_FRAME_FOLDER")
        if self.guidance == "keyframes" and not self.keyframes and not self.motion:
            raise InputError("--guidance keyframes needs --keyframes FILE.json or --motion NAME")
        if self.deformer not in ("poisson", "arap"):
            raise InputError(f"--deformer must be poisson or arap, not {self.deformer!r}")
        if self.posing_iterations < 0:
            raise InputError(f"--posing-iterations must be >= 0, got {self.posing_iterations}")
        if self.frames < 2:
            raise InputError(f"--frames must be at least 2, got {self.frames}")
        if self.size < 16:
            raise InputError(f"--size must be at least 16 px, got {self.size}")
        if self.train_size is not None and self.train_size < 16:
            raise InputError(f"--train-size must be at least 16 px (0 = the full --size), got {self.train_size}")
        if self.optim.plateau_patience is not None and self.optim.plateau_patience < 0:
            raise InputError("--plateau-patience must be >= 0 (0 = never stop early), "
                             f"got {self.optim.plateau_patience}")
        if not self.optim.flow_weight >= 0:
            raise InputError(f"--flow-weight must be >= 0, got {self.optim.flow_weight}")
        if not self.optim.flow_jacobian_weight >= 0:
            raise InputError(f"optim.flow_jacobian_weight must be >= 0, got {self.optim.flow_jacobian_weight}")
        if self.optim.steps < 0:
            raise InputError(f"--steps must be >= 0, got {self.optim.steps}")
        if self.device not in DEVICES:
            raise InputError(f"--device must be auto, cpu or cuda, not {self.device!r}")
        if self.render.size != self.size:
            raise InputError(f"render.size ({self.render.size}) is derived from size ({self.size}); set size only")
        parse_background(self.background)
        if self.motion and self.motion not in available_motions():
            check_motion_file(self.motion, self.motion_part, self.motion_range)
        elif self.motion_range is not None or self.motion_retarget is not None:
            raise InputError("--motion-range and --retarget apply to a motion file: give it with --motion FILE")

    def clipart_spec(self) -> ClipartSpec:
        """What the clipart and its mesh are built from (:func:`~flexiclip.train.components.load_clipart_for`)."""
        return ClipartSpec(**{f.name: getattr(self, f.name) for f in dataclasses.fields(ClipartSpec)})

    def resolve(self) -> RunConfig:
        """Validate, and return a copy with the implied values filled in.

        ``guidance`` becomes :attr:`implied_guidance`, and ``device``
        ``auto`` the device this machine has (:func:`flexiclip.hardware.resolve_device`).

        Raises
        ------
        InputError
            :meth:`validate` failed, or ``cuda`` was asked for and there is none.
        """
        self.validate()
        cfg = copy.deepcopy(self)
        cfg.guidance = cfg.implied_guidance
        cfg.device = str(resolve_device(cfg.device))
        return cfg
