"""``animate(config)``: build, optimise and write one run folder (:func:`flexiclip.api.animate` wraps it)."""

from __future__ import annotations

import logging

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from flexiclip.clipart.clipart import Clipart
from flexiclip.deform.flip_free_refine import flip_free_refine
from flexiclip.mesh.mesh import Mesh
from flexiclip.render.canvas_fit import canvas_fit, content_fit
from flexiclip.rig.rig import rig_line
from flexiclip.io_utils import atomic_write_text
from flexiclip.runs.layout import ANIMATION_FILES, CONFIG, KEYFRAMES, RETARGET
from flexiclip.runs.staging import invalidate_derived, remove_run_outputs
from flexiclip.runs.write import RunOutputs, write_run_folder
from flexiclip.train.components import Components, build_components
from flexiclip.train.config import RunConfig
from flexiclip.train.config_io import save_config
from flexiclip.train.early_build import ClipartSpec, EarlyBuild
from flexiclip.train.motion_rerun import EARLY_STEP, Reruns, clearly_broken, may_rerun, rerun_config
from flexiclip.train.trainer import StepCallback, Trainer, TrainResult

log = logging.getLogger(__name__)


@dataclass
class AnimateResult:
    """What :func:`animate` did (``final_losses`` is the last step's ``log.jsonl`` record)."""

    steps_done: int
    seconds: float
    final_losses: dict[str, float]
    outputs: RunOutputs
    rig_line: str = ""  # which rig the run used and where it came from (:func:`~flexiclip.rig.rig.rig_line`)


@torch.no_grad()
def final_motion(cfg: RunConfig, c: Components) -> tuple[torch.Tensor, np.ndarray, tuple[float, np.ndarray]]:
    """The trained motion: ``(N, V, 2)`` mesh vertices (folds repaired), ``(N, M, 2)`` keypoints
    and the framing ``(scale, offset)`` applied to both.

    With rotation-aware posing and the Poisson deformer (``cfg.unfold_flips``), triangles
    that folded over are refined away (:func:`~flexiclip.deform.flip_free_refine.flip_free_refine`).
    A built-in motion whose mesh leaves the canvas at any frame is framed whole: one scale
    and offset for every frame (:func:`~flexiclip.render.canvas_fit.canvas_fit`). Key poses
    of the user's own are left where the user put them. ``cfg.fit`` (``--fit``) frames every
    clip so that its extent fills the canvas (:func:`~flexiclip.render.canvas_fit.content_fit`).
    """
    motion = c.motion()
    mesh = c.mesh
    final = motion.vertices.detach()
    if cfg.unfold_flips and cfg.deformer == "poisson" and cfg.posing_iterations > 0:
        final = flip_free_refine(final, torch.as_tensor(mesh.vertices, dtype=final.dtype, device=final.device),
                                 torch.as_tensor(mesh.faces, dtype=torch.int64, device=final.device),
                                 torch.as_tensor(mesh.handle_vertex, dtype=torch.int64, device=final.device))
    keypoints = motion.keypoints.detach().to("cpu", torch.float64).numpy()
    points = final.detach().to("cpu", torch.float64).numpy()
    scale, offset = canvas_fit(points, cfg.size) if cfg.motion else (1.0, np.zeros(2))
    if cfg.fit:  # --fit: the clip's extent over all frames fills the canvas
        scale, offset = content_fit(points, cfg.size)
    if scale != 1.0 or offset.any():  # the figure left the picture: frame the whole clip
        log.info("clip framed (--fit, or it left the canvas): scale %.3f, offset (%.1f, %.1f) px", scale, *offset)
        final = final * scale + torch.as_tensor(offset, dtype=final.dtype, device=final.device)
        keypoints = keypoints * scale + offset
    return final, keypoints, (scale, offset)


#: The clipart and mesh of a try, and the spec they were built from.
_Built = tuple[ClipartSpec, Clipart, Mesh]


class _Rerun(Exception):
    """A try judged early (:class:`_EarlyJudge`): train ``config`` instead."""

    def __init__(self, config: RunConfig) -> None:
        super().__init__("rerun")
        self.config = config


class _EarlyJudge:
    """A step callback that judges a built-in motion's try after ``EARLY_STEP`` steps (only a
    try that :func:`~flexiclip.train.motion_rerun.may_rerun`: other runs pay nothing).

    A clip clearly broken by then (:func:`~flexiclip.train.motion_rerun.clearly_broken`) goes to
    :func:`~flexiclip.train.motion_rerun.rerun_config` at once: its next try raises
    :class:`_Rerun`, and no next try (``judged`` set) keeps training this one to its end.
    The posing's warm start is left as training had it, so a try that trains on is the
    same as without the check.
    """

    def __init__(self, run: RunConfig, reruns: Reruns, then: StepCallback | None) -> None:
        self.run, self.reruns, self.then = run, reruns, then
        self.c: Components | None = None  # the try's components, once built
        self.judged = False

    def __call__(self, step: int, total: int, record: dict) -> None:
        if self.then is not None:
            self.then(step, total, record)
        c = self.c
        if step != EARLY_STEP or c is None or c.key_poses is None or not may_rerun(self.run, self.reruns,
                                                                                   c.key_poses.fitted):
            return  # no rerun can follow (key poses or a motion file of the user's): nothing to judge
        warm = getattr(c.motion, "warm_rotations", None)
        with torch.no_grad():
            vertices = c.motion().vertices.detach().cpu().double().numpy()
        if warm is not None:
            c.motion.warm_rotations = warm
        if not clearly_broken(vertices, c.mesh):
            return
        self.judged = True
        again = rerun_config(self.run, self.reruns, c.key_poses.fitted, c.key_poses.poses, vertices, c.mesh, c.clipart)
        if again is not None:
            raise _Rerun(again)


def _optimise(run: RunConfig, device: str, out: Path, resume: bool, progress: bool,
              callback: StepCallback | None, judge: _EarlyJudge | None = None,
              early: EarlyBuild | None = None, built: _Built | None = None) -> tuple[Components, TrainResult]:
    """Build the components of ``run`` and optimise them into ``out`` (steps 1–3 of :func:`animate`).

    ``judge`` (a fresh run of a built-in motion) is given the components and wraps ``callback``;
    the clipart and mesh are an earlier try's (``built``) or the helper process's (``early``)
    where they were built from the same :class:`~flexiclip.train.early_build.ClipartSpec`.
    """
    spec = run.clipart_spec()
    if built is not None and built[0] == spec:
        prepared: tuple[Clipart, Mesh] | None = built[1:]
    else:
        prepared = early.take(spec) if early is not None else None
    components = build_components(run, *(prepared or ()))
    if judge is not None:
        judge.c = components
        callback = judge
    out.mkdir(parents=True, exist_ok=True)
    trainer = Trainer(run, components, out)
    saved = dataclasses.replace(run, device=device)
    if resume:
        trainer.resume()
        save_config(saved, out / CONFIG)  # --steps may have extended the run
    else:
        remove_run_outputs(out)
        save_config(saved, out / CONFIG)
        if components.key_poses is not None:  # the key poses used, editable and rerunnable with --keyframes
            atomic_write_text(out / KEYFRAMES, json.dumps(components.key_poses.to_json(run.size), indent=1) + "\n")
        if components.key_poses is not None and components.key_poses.retarget is not None:  # editable: --retarget
            atomic_write_text(out / RETARGET, json.dumps(components.key_poses.retarget, indent=1) + "\n")
    return components, trainer.run(progress=progress, callback=callback)


def animate(cfg: RunConfig, resume: bool = False, progress: bool = True, hq_scale: int | None = None,
            out_dir: Path | None = None, callback: StepCallback | None = None,
            early: EarlyBuild | None = None) -> AnimateResult:
    """Build the components, optimise, and write the run folder ``cfg.out``.

    1. Validate and resolve the config (:meth:`RunConfig.resolve`) and build clipart,
       mesh, motion model, renderer, guidance (bad input fails here, before anything is
       written).
    2. Fresh run: remove FlexiClip's files of an earlier run in the folder (user files
       stay) and save ``config.yaml`` (and ``keyframes.json``, the key poses of keyframes /
       motion guidance). On ``resume`` restore ``checkpoint.pt`` instead (a corrupt or
       foreign one is an :class:`~flexiclip.errors.InputError`, and the folder is left as it was).
    3. Optimise with checkpoints every ``cfg.optim.checkpoint_every`` steps.
    4. A built-in motion whose trained clip lost its shape (folded faces, faces stretched
       past 2x, a third of the figure thrown far) is run again at a lower amplitude or with
       another part, at most :data:`~flexiclip.train.motion_rerun.RERUNS` times
       (:func:`~flexiclip.train.motion_rerun.rerun_config`). A try clearly broken after
       :data:`~flexiclip.train.motion_rerun.EARLY_STEP` steps is judged then, without the
       rest of its training.
    5. Drop files derived from the old frames (``metrics.json``), then write frames,
       GIF, MP4, SVGs, previews, trajectories and meshes.

    ``hq_scale`` overrides ``cfg.hq_scale``; ``out_dir`` writes the run into another
    folder than ``cfg.out`` (``--overwrite`` stages the new run there; ``config.yaml``
    still names ``cfg.out``). ``callback(step, total_steps, record)`` is called after
    every optimisation step (progress in a web page; an exception it raises stops the run).
    ``config.yaml`` keeps the device as asked (``auto`` picks again when the run is resumed).
    ``early`` (the console script's :class:`~flexiclip.train.early_build.EarlyBuild`) may hold the
    clipart and mesh, built while torch was imported, and draws half of the export frames.
    """
    if hq_scale is not None:
        cfg.hq_scale = hq_scale
    run = cfg.resolve()
    out = Path(run.out if out_dir is None else out_dir)
    reruns = Reruns(run.motion_amplitude, run.motion_part)
    built: _Built | None = None  # the clipart and mesh of the try before (a rerun changes neither)
    while True:
        judge = None if resume else _EarlyJudge(run, reruns, callback)
        try:
            components, result = _optimise(run, cfg.device, out, resume, progress, callback, judge, early, built)
        except _Rerun as again:  # a built-in motion's try clearly broke early: the next one
            if judge is not None and judge.c is not None:
                built = (run.clipart_spec(), judge.c.clipart, judge.c.mesh)
            run = again.config
            continue
        built = (run.clipart_spec(), components.clipart, components.mesh)
        vertices, keypoints, (scale, offset) = final_motion(run, components)
        key = components.key_poses
        rerun = None
        if not resume and key is not None and not (judge is not None and judge.judged):
            unframed = (vertices - torch.as_tensor(offset, dtype=vertices.dtype, device=vertices.device)) / scale
            rerun = rerun_config(run, reruns, key.fitted, key.poses, unframed.cpu().double().numpy(),
                                 components.mesh, components.clipart)
        if rerun is None:
            break
        run = rerun  # a built-in motion that lost its shape: again, lower or another part (the warning says so)
    invalidate_derived(out)
    if run.hq_scale <= 0:  # an HQ video of earlier frames would not match the new ones
        for stale in out.glob(Path(ANIMATION_FILES["hq"]).stem + ".*"):
            stale.unlink()
    if components.key_poses is not None and (scale != 1.0 or offset.any()):  # the key poses as framed
        framed = dataclasses.replace(components.key_poses, poses=components.key_poses.poses * scale + offset)
        atomic_write_text(out / KEYFRAMES, json.dumps(framed.to_json(run.size), indent=1) + "\n")
    outputs = write_run_folder(run, components.clipart, components.mesh, vertices, keypoints, out,
                               hq_scale=run.hq_scale, helper=None if early is None else early.helper)
    return AnimateResult(result.steps_done, result.seconds, result.final_losses, outputs,
                         rig_line(components.clipart.rig))
