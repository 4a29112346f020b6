"""``animate(config)``: the whole FlexiClip run as one function call."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from flexiclip.train.components import build_components
from flexiclip.train.config import RunConfig, save_config
from flexiclip.train.run_outputs import RunOutputs, write_run_outputs
from flexiclip.train.trainer import StepCallback, Trainer


@dataclass
class AnimateResult:
    """What :func:`animate` did."""

    steps_done: int
    seconds: float
    final_losses: dict[str, float]
    outputs: RunOutputs


def animate(cfg: RunConfig, resume: bool = False, progress: bool = True, hq_scale: int = 0,
            callback: StepCallback | None = None) -> AnimateResult:
    """Build the components, optimise, and write the run folder ``cfg.out``.

    1. Validate the config and build clipart, mesh, motion model, renderer, guidance
       (bad input fails here, before anything is written).
    2. Save ``config.yaml``; on ``resume`` restore ``checkpoint.pt`` instead.
    3. Optimise with checkpoints every ``cfg.optim.checkpoint_every`` steps.
    4. Write frames, GIF, MP4, SVGs, previews, trajectories and meshes.

    ``callback(step, total_steps, record)`` is called after every optimisation step
    (progress in a web page; an exception it raises stops the run).
    """
    components = build_components(cfg)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    trainer = Trainer(cfg, components, out)
    if resume:
        trainer.resume()
    else:
        save_config(cfg, out / "config.yaml")
        for stale in ("log.jsonl", "checkpoint.pt"):
            (out / stale).unlink(missing_ok=True)
    result = trainer.run(progress=progress, callback=callback)
    outputs = write_run_outputs(cfg, components, out, hq_scale=hq_scale)
    return AnimateResult(result.steps_done, result.seconds, result.final_losses, outputs)
