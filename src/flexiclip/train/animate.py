"""``animate(config)``: the whole FlexiClip run as one function call."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from flexiclip.io_utils import atomic_write_text
from flexiclip.train.components import build_components
from flexiclip.train.config import RunConfig, save_config
from flexiclip.train.run_outputs import RunOutputs, write_run_outputs
from flexiclip.train.trainer import Trainer


@dataclass
class AnimateResult:
    """What :func:`animate` did."""

    steps_done: int
    seconds: float
    final_losses: dict[str, float]
    outputs: RunOutputs


def animate(cfg: RunConfig, resume: bool = False, progress: bool = True, hq_scale: int = 0) -> AnimateResult:
    """Build the components, optimise, and write the run folder ``cfg.out``.

    1. Validate the config and build clipart, mesh, motion model, renderer, guidance
       (bad input fails here, before anything is written).
    2. Save ``config.yaml`` (and ``keyframes.json``, the key poses of keyframes /
       motion guidance); on ``resume`` restore ``checkpoint.pt`` instead.
    3. Optimise with checkpoints every ``cfg.optim.checkpoint_every`` steps.
    4. Write frames, GIF, MP4, SVGs, previews, trajectories and meshes.
    """
    components = build_components(cfg)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    trainer = Trainer(cfg, components, out)
    if resume:
        trainer.resume()
    else:
        save_config(cfg, out / "config.yaml")
        if components.key_poses is not None:  # the key poses used, editable and rerunnable with --keyframes
            atomic_write_text(out / "keyframes.json",
                              json.dumps(components.key_poses.to_json(cfg.size), indent=1) + "\n")
        for stale in ("log.jsonl", "checkpoint.pt"):
            (out / stale).unlink(missing_ok=True)
    result = trainer.run(progress=progress)
    outputs = write_run_outputs(cfg, components, out, hq_scale=hq_scale)
    return AnimateResult(result.steps_done, result.seconds, result.final_losses, outputs)
