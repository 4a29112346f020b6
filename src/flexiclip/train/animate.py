"""``animate(config)``: the whole FlexiClip run as one function call."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from flexiclip.io_utils import atomic_write_text
from flexiclip.train.components import build_components
from flexiclip.train.config import RunConfig, save_config
from flexiclip.train.run_files import invalidate_derived, remove_run_outputs
from flexiclip.train.run_outputs import RunOutputs, write_run_outputs
from flexiclip.train.trainer import StepCallback, Trainer


@dataclass
class AnimateResult:
    """What :func:`animate` did."""

    steps_done: int
    seconds: float
    final_losses: dict[str, float]
    outputs: RunOutputs


def animate(cfg: RunConfig, resume: bool = False, progress: bool = True, hq_scale: int | None = None,
            out_dir: Path | None = None, callback: StepCallback | None = None) -> AnimateResult:
    """Build the components, optimise, and write the run folder ``cfg.out``.

    1. Validate the config and build clipart, mesh, motion model, renderer, guidance
       (bad input fails here, before anything is written).
    2. Fresh run: remove FlexiClip's files of an earlier run in the folder (user files
       stay) and save ``config.yaml`` (and ``keyframes.json``, the key poses of keyframes /
       motion guidance). On ``resume`` restore ``checkpoint.pt`` instead (a corrupt or foreign one is an :class:`~flexiclip.errors.InputError`, and the
       folder is left as it was).
    3. Optimise with checkpoints every ``cfg.optim.checkpoint_every`` steps.
    4. Drop files derived from the old frames (``metrics.json``), then write frames,
       GIF, MP4, SVGs, previews, trajectories and meshes.

    ``hq_scale`` overrides ``cfg.hq_scale``; ``out_dir`` writes the run into another
    folder than ``cfg.out`` (``--overwrite`` stages the new run there; ``config.yaml``
    still names ``cfg.out``). ``callback(step, total_steps, record)`` is called after
    every optimisation step (progress in a web page; an exception it raises stops the run).
    """
    if hq_scale is not None:
        cfg.hq_scale = hq_scale
    components = build_components(cfg)
    out = Path(cfg.out if out_dir is None else out_dir)
    out.mkdir(parents=True, exist_ok=True)
    trainer = Trainer(cfg, components, out)
    if resume:
        trainer.resume()
        save_config(cfg, out / "config.yaml")  # --steps may have extended the run
    else:
        remove_run_outputs(out)
        save_config(cfg, out / "config.yaml")
        if components.key_poses is not None:  # the key poses used, editable and rerunnable with --keyframes
            atomic_write_text(out / "keyframes.json",
                              json.dumps(components.key_poses.to_json(cfg.size), indent=1) + "\n")
    result = trainer.run(progress=progress, callback=callback)
    invalidate_derived(out)
    if cfg.hq_scale <= 0:  # an HQ video of earlier frames would not match the new ones
        for stale in out.glob("animation_hq.*"):
            stale.unlink()
    outputs = write_run_outputs(cfg, components, out, hq_scale=cfg.hq_scale)
    return AnimateResult(result.steps_done, result.seconds, result.final_losses, outputs)
