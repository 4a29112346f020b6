"""``flexiclip demo``: the offline demo on the bundled character Pip.

Pip raises his arm, waves twice while bobbing and lowers it: seven key poses
(``pip_wave_keyframes.json``, made from the built-in ``wave`` motion plus a bob),
more than one Bézier per keypoint can say. The keyframes guidance turns them into
an ARAP target video plus a keypoint term, and FlexiClip's full chain (piecewise
Bézier trajectories, one segment per key interval → Poisson posing → temporal
Jacobians → renderer) is optimised to match, with the flow-matching loss on. The
trajectories close C¹ on the rest pose, so the clip plays as a seamless loop. No model weights are
needed, and once installed it finishes in about 15 s on a laptop CPU.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from flexiclip.commands.options import add_threads_option
from flexiclip.examples import example_path

if TYPE_CHECKING:
    from flexiclip.train.early_build import EarlyBuild

HELP = "offline demo on the bundled example character"
DEMO_PROMPT = "a cheerful boy waves hello"
DEMO_STEPS = 150
#: What ``run`` imports, loaded first by the console script (:func:`flexiclip.cli.preload_modules`).
PRELOAD = ("flexiclip.api",)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``flexiclip demo``."""
    p.add_argument("--out", type=Path, default=Path("demo_out"), help="output folder (default demo_out)")
    p.add_argument("--steps", type=int, default=None, help="optimisation steps (default: the demo's)")
    p.add_argument("--frames", type=int, default=None, help="number of frames (default 24)")
    p.add_argument("--size", type=int, default=None, help="canvas size in px (default 256; 128 is 4x quicker)")
    add_threads_option(p)


def demo_config(out: Path, steps: int | None = None, frames: int | None = None,
                size: int | None = None):  # -> RunConfig
    """The demo's :class:`~flexiclip.train.config.RunConfig` (24 frames, 256 px unless given)."""
    from flexiclip.train.config import RunConfig

    cfg = RunConfig(clipart=str(example_path("pip.svg")), prompt=DEMO_PROMPT, out=str(out),
                    guidance="keyframes", keyframes=str(example_path("pip_wave_keyframes.json")),
                    device="cpu", frames=frames or 24, fps=10, size=size or 256)
    cfg.optim.steps = DEMO_STEPS if steps is None else steps
    cfg.trajectory.looping = True
    return cfg


def start_early(args: argparse.Namespace) -> EarlyBuild | None:
    """Fork the helper process and have it load and mesh Pip while torch is imported
    (:mod:`flexiclip.train.early_build`)."""
    from flexiclip.train.early_build import EarlyBuild

    return EarlyBuild.start({"clipart": str(example_path("pip.svg")), "size": args.size or 256})


def run(args: argparse.Namespace, early: EarlyBuild | None = None) -> int:
    """Run the demo into ``args.out``; returns the exit status (``early``: :func:`start_early`'s)."""
    from flexiclip.api import animate
    from flexiclip.commands.animate import note_kept
    from flexiclip.errors import InputError
    from flexiclip.hardware import apply_threads
    from flexiclip.runs.layout import CONFIG
    from flexiclip.train.config_io import load_config

    apply_threads(args.threads)
    out = Path(args.out)
    if (out / CONFIG).exists():
        if Path(load_config(out / CONFIG).clipart).name != "pip.svg":
            raise InputError(f"{out} holds another run; give the demo an empty or earlier demo folder with --out")
    cfg = demo_config(out, args.steps, frames=args.frames, size=args.size)
    print(f"FlexiClip demo: animating the bundled character Pip ({cfg.frames} frames, {cfg.size} px, "
          f"{cfg.optim.steps} steps, CPU) into {out}/", file=sys.stderr)
    t0 = time.perf_counter()
    result = animate(cfg, replace=True, progress=True, early=early)  # an earlier demo is replaced as a whole
    note_kept(result.kept_files)
    print(f"done in {time.perf_counter() - t0:.0f} s: {out}/animation.gif, {out}/animation.mp4, "
          f"{out}/animation.svg (open in a browser), {out}/contact_sheet.png")
    return 0
