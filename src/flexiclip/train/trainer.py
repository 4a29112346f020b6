"""The optimisation loop of ``flexiclip animate``.

Each step: (1) motion model → meshes, (2) render the video (and, for the flow
loss, the spatial-posing video), (3) augment both with one shared draw when the
prior is a diffusion model, (4) guidance at one shared noise draw → named
losses, (5) total loss ``L_SDS + λ·L_flow`` (+ the keypoint term of key
poses, + bone loss for ARAP) from
:func:`~flexiclip.guidance.flow_loss.total_loss`, (6) NaN
guard, backward, clip, Adam step. Checkpoints are atomic; a resumed run repeats
the uninterrupted one exactly on CPU.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from collections.abc import Callable
from typing import Any

import torch
from tqdm.auto import tqdm

from flexiclip.errors import InputError, OptimisationError
from flexiclip.guidance.augment import augment_video
from flexiclip.guidance.base import GuidanceOutput
from flexiclip.guidance.flow_loss import flow_matching_loss, total_loss
from flexiclip.guidance.keypoint_loss import keypoint_loss
from flexiclip.guidance.target import TargetGuidance
from flexiclip.io_utils import atomic_write_text, inside
from flexiclip.motion.arap_motion import bone_length_loss
from flexiclip.motion.motion_model import MotionModel, MotionOutput
from flexiclip.train.adam import WarmupAdam
from flexiclip.train.checkpoint import load_checkpoint, save_checkpoint
from flexiclip.train.components import Components
from flexiclip.train.config import RunConfig
from flexiclip.train.memory import retain_freed_memory
from flexiclip.train.plateau import PlateauState, plateau_rule

log = logging.getLogger(__name__)

#: The target prior is computed on the cells (:mod:`flexiclip.render.cell_frames`) while its target
#: differs from the background at no more than this fraction of the pixels.
CELLS_MAX_FRACTION = 0.5

#: ``callback(step, total_steps, record)`` of :meth:`Trainer.run`, called after every step.
StepCallback = Callable[[int, int, dict[str, float]], None]


@dataclass
class TrainResult:
    """Outcome of :meth:`Trainer.run`."""

    steps_done: int
    final_losses: dict[str, float] = field(default_factory=dict)
    seconds: float = 0.0


class Trainer:
    """Optimises the motion model of ``components`` against its guidance.

    Parameters
    ----------
    cfg : RunConfig
        Run options (``cfg.optim`` holds the optimiser settings).
    components : Components
        Built by :func:`flexiclip.train.components.build_components`.
    out : Path
        Run folder (``log.jsonl`` and ``checkpoint.pt`` go here).
    """

    def __init__(self, cfg: RunConfig, components: Components, out: Path) -> None:
        self.cfg = cfg
        self.c = components
        self.out = Path(out)
        self.step = 0
        retain_freed_memory()  # each step's video-sized buffers are reused, not faulted in again
        self.generator = torch.Generator(device="cpu").manual_seed(cfg.seed + 1)
        motion = components.motion
        temporal = [p for n, p in motion.named_parameters() if n.startswith("temporal.")]
        spatial = [p for n, p in motion.named_parameters() if not n.startswith("temporal.")]
        groups = [{"params": spatial, "lr": cfg.optim.lr}]
        if temporal:
            groups.append({"params": temporal, "lr": cfg.optim.lr_temporal})
        #: Adam with the linear warm-up (torch.optim.Adam + LambdaLR's arithmetic, without their
        #: torch._dynamo import)
        self.optimizer = WarmupAdam(groups, warmup_steps=cfg.optim.warmup_steps)
        self.edges = torch.as_tensor(components.clipart.rig.edges, dtype=torch.int64, device=components.device)
        o = cfg.optim
        #: when the run stops early (:func:`~flexiclip.train.plateau.plateau_rule`) and its bookkeeping
        self.plateau_rule = plateau_rule(cfg.guidance, o.plateau_patience, o.plateau_tolerance, o.warmup_steps,
                                         warm_started=components.key_poses is not None and o.fit_key_poses)
        self.plateau = PlateauState()
        self._keep_cells: tuple[torch.Tensor | None] | None = None  # (_cells_to_keep's answer,) once decided
        self.stopped_early = False
        self.log_path = inside(self.out, "log.jsonl")
        self.ckpt_path = inside(self.out, "checkpoint.pt")

    # -- one step -------------------------------------------------------------------------
    def losses(self) -> dict[str, torch.Tensor]:
        """Named losses of the current parameters (``total`` included)."""
        cfg, c = self.cfg, self.c
        out = c.motion()
        # the flow loss compares X_J with X_{J^P}: only meaningful with temporal Jacobians on
        use_flow = cfg.optim.use_flow and bool(getattr(c.motion, "temporal_enabled", False))
        g = self._guide(out, use_flow)
        losses: dict[str, torch.Tensor] = {"sds": g.losses["sds"]}
        if use_flow:
            losses.update(flow_matching_loss(g, out.jacobians, out.jac_spatial, cfg.optim.flow_jacobian_weight))
        extra: dict[str, float] = {}
        if c.keypoint_targets is not None:
            losses["keypoint"] = keypoint_loss(out.keypoints, c.keypoint_targets, cfg.size, c.keypoint_weights)
            extra["keypoint"] = cfg.optim.keypoint_weight
        if cfg.deformer == "arap" and cfg.optim.bone_weight > 0:
            losses["bone"] = bone_length_loss(out.keypoints, self.edges)
            extra["bone"] = cfg.optim.bone_weight
        losses["total"] = total_loss(losses, flow_weight=cfg.optim.flow_weight, use_flow=use_flow, extra=extra)
        return losses

    def _guide(self, out: MotionOutput, use_flow: bool) -> GuidanceOutput:
        """The guidance's losses of the rendered motion (``X_J``, and ``X_{J^P}`` for the flow loss)."""
        cfg, c = self.cfg, self.c
        keep = self._cells_to_keep()
        spatial_vertices = out.vertices_spatial.detach() if use_flow else None
        if keep is not None:  # the target prior: rendered and compared at the cells that can differ (exact)
            assert isinstance(c.guidance, TargetGuidance)
            frames, spatial = c.renderer.render_pair_cells(out.vertices, spatial_vertices, keep)
            return c.guidance.on_cells(frames, reference=spatial, generator=self.generator)
        reference = None
        if spatial_vertices is not None:  # X_{J^P} is a constant of the flow loss: no graph, X_J's rasterisation
            rendered, spatial_out = c.renderer.render_pair(out.vertices, spatial_vertices)
            video, reference = rendered.rgb, spatial_out.rgb
        else:
            video = c.renderer(out.vertices).rgb
        if c.uses_diffusion_prior and cfg.augment.enabled:
            both = video if reference is None else torch.cat([video, reference])
            both = augment_video(both, self.generator, cfg.augment)
            video, reference = (both, None) if reference is None else both.split(video.shape[0])
            reference = None if reference is None else reference.detach()  # one shared draw, no graph kept
        return c.guidance(video, reference=reference, generator=self.generator)

    def _cells_to_keep(self) -> torch.Tensor | None:
        """The cells where the target prior's target is not background, or ``None`` for the dense frames.

        The cells path (:meth:`~flexiclip.render.mesh_renderer.MeshRenderer.render_pair_cells`) serves
        the target and key-pose priors, unless the renderer renders in chunks (to bound memory) or the
        target differs from the background at most pixels (a real video: nothing to save).
        """
        if self._keep_cells is None:  # the components are fixed for the trainer's life: decided once
            c, keep = self.c, None
            if (isinstance(c.guidance, TargetGuidance) and not c.uses_diffusion_prior
                    and not c.renderer.config.chunk_frames and c.renderer.num_active_faces > 0):
                keep = c.guidance.off_background(c.renderer.background)
                keep = keep if keep.numel() <= CELLS_MAX_FRACTION * c.guidance.target[:, 0].numel() else None
            self._keep_cells = (keep,)
        return self._keep_cells[0]

    def train_step(self) -> dict[str, float]:
        """One optimisation step; raises :class:`OptimisationError` on NaN/inf."""
        t0 = time.perf_counter()
        losses = self.losses()
        total = losses["total"]
        if not torch.isfinite(total):
            self._diverged(f"the loss became {total.item()}")
        self.optimizer.zero_grad(set_to_none=True)
        total.backward()
        params = [p for grp in self.optimizer.param_groups for p in grp["params"] if p.grad is not None]
        gnorm = torch.nn.utils.clip_grad_norm_(params, self.cfg.optim.grad_clip if self.cfg.optim.grad_clip > 0
                                               else float("inf"))
        if not torch.isfinite(gnorm):
            self._diverged("a gradient became NaN/inf")
        self.optimizer.step()
        self.step += 1
        record = {k: float(v.detach()) for k, v in losses.items()}
        record.update(step=self.step, grad_norm=float(gnorm), seconds=time.perf_counter() - t0)
        return record

    def _diverged(self, what: str) -> None:
        kept = (f"the last good checkpoint is {self.ckpt_path}" if self.ckpt_path.exists()
                else "no checkpoint was written yet")
        raise OptimisationError(
            f"optimisation diverged at step {self.step + 1}: {what}; {kept} — try a lower --lr or another --seed")

    # -- state ----------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """Everything needed to resume bit-identically."""
        return {
            "step": self.step,
            "motion": self.c.motion.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "scheduler": {"last_epoch": self.optimizer.steps_done},
            "generator": self.generator.get_state(),
            "torch_rng": torch.get_rng_state(),
            "warm_rotations": getattr(self.c.motion, "warm_rotations", None),
            "plateau": self.plateau.as_dict(),
        }

    def load_state(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state` output."""
        self.c.motion.load_state_dict(state["motion"])
        self.optimizer.load_state_dict(state["optimizer"], steps_done=int(state["scheduler"]["last_epoch"]))
        self.generator.set_state(state["generator"])
        torch.set_rng_state(state["torch_rng"])
        if isinstance(self.c.motion, MotionModel):
            self.c.motion.warm_rotations = state.get("warm_rotations")
        self.plateau = PlateauState.from_dict(state.get("plateau"))
        self.step = int(state["step"])

    def checkpoint(self) -> None:
        save_checkpoint(self.ckpt_path, self.state())

    def resume(self) -> int:
        """Load ``checkpoint.pt`` and trim ``log.jsonl`` to its step; returns the step.

        A checkpoint of another run (other mesh, rig or options) is an :class:`InputError`.
        """
        state = load_checkpoint(self.ckpt_path)
        try:
            self.load_state(state)
        except (KeyError, RuntimeError, ValueError, TypeError, IndexError) as exc:
            what = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise InputError(f"{self.ckpt_path} does not belong to this run ({what[:160]}); restore the run's "
                             "own checkpoint, or start again with --overwrite") from None
        if self.log_path.exists():
            kept = [ln for ln in self.log_path.read_text(encoding="utf-8").splitlines()
                    if ln.strip() and json.loads(ln).get("step", 0) <= self.step]
            atomic_write_text(self.log_path, "".join(k + "\n" for k in kept))
        return self.step

    def plateaued(self, total: float) -> bool:
        """Take this step's total loss; True once the run has stopped improving.

        The run has plateaued when its loss (raw for the offline priors, smoothed for the
        diffusion prior) has not dropped by ``plateau_tolerance`` (relative) below its
        best for the rule's patience (:mod:`flexiclip.train.plateau`).
        """
        return self.plateau.update(self.plateau_rule, self.step, total)

    # -- the loop -------------------------------------------------------------------------
    def run(self, progress: bool = True, callback: StepCallback | None = None) -> TrainResult:
        """Optimise until ``cfg.optim.steps``; checkpoint every ``checkpoint_every`` steps.

        ``callback(step, total_steps, record)`` runs after every step (``record`` is the
        step's ``log.jsonl`` entry: losses, grad norm, seconds); an exception it raises
        stops the run after that step's log line (e.g. a Cancel button).
        """
        steps = self.cfg.optim.steps
        every = max(1, self.cfg.optim.checkpoint_every)
        t0 = time.perf_counter()
        last: dict[str, Any] = {}  # the step's losses (floats), and "stopped" on the step a plateau ends
        bar = tqdm(total=steps, initial=self.step, disable=not progress, desc="animate", unit="step",
                   dynamic_ncols=True)
        try:
            with self.log_path.open("a", encoding="utf-8") as logf:
                while self.step < steps:
                    last = self.train_step()
                    stop = self.plateaued(last["total"])
                    if stop:
                        last = {**last, "stopped": "plateau"}
                    logf.write(json.dumps(last) + "\n")
                    logf.flush()
                    bar.update(1)
                    bar.set_postfix(loss=f"{last['total']:.4g}")
                    if stop:
                        self.stopped_early = True
                        bar.set_postfix(loss=f"{last['total']:.4g}", stopped="plateau")
                        log.info("loss plateaued: stopped at step %d of %d (no %.0f%% gain in %d steps)",
                                 self.step, steps, 100 * self.plateau_rule.tolerance, self.plateau_rule.patience)
                    if self.step % every == 0 or self.step == steps or stop:
                        self.checkpoint()
                    if callback is not None:
                        callback(self.step, steps, last)
                    if stop:
                        break
        finally:
            bar.close()
        if not self.ckpt_path.exists():
            self.checkpoint()
        return TrainResult(self.step, last, time.perf_counter() - t0)
