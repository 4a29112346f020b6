"""``flexiclip demo``: the offline demo on the bundled character Pip.

Pip raises his arm, waves twice while bobbing and lowers it: seven key poses
(``pip_wave_keyframes.json``, made from the built-in ``wave`` motion plus a bob),
more than one Bézier per keypoint can say. The keyframes guidance turns them into
an ARAP target video plus a keypoint term, and FlexiClip's full chain (piecewise
Bézier trajectories, one segment per key interval → Poisson posing → temporal
Jacobians → renderer) is optimised to match, with the flow-matching loss on. The
trajectories close C¹ on the rest pose, so the clip plays as a seamless loop. No model weights are
needed, and it finishes in a few minutes on a laptop CPU.
"""

from __future__ import annotations

import argparse
import sys
import time
from importlib.resources import files
from pathlib import Path

DEMO_PROMPT = "a cheerful boy waves hello"
DEMO_STEPS = 150


def example_path(name: str) -> Path:
    """Path of a bundled example file (``pip.svg``, ``pip_rig.json``, ...)."""
    return Path(str(files("flexiclip") / "examples" / name))


def demo_config(out: Path, steps: int | None = None, frames: int | None = None,
                size: int | None = None):  # -> RunConfig
    """The demo's :class:`~flexiclip.train.config.RunConfig` (24 frames, 256 px unless given)."""
    from flexiclip.train.config import RunConfig

    cfg = RunConfig(clipart=str(example_path("pip.svg")), prompt=DEMO_PROMPT, out=str(out),
                    guidance="keyframes", keyframes=str(example_path("pip_wave_keyframes.json")),
                    device="cpu", frames=frames or 24, fps=10, size=size or 256)
    cfg.render.size = cfg.size
    cfg.optim.steps = DEMO_STEPS if steps is None else steps
    cfg.trajectory.looping = True
    return cfg


def run_demo(args: argparse.Namespace) -> int:
    """Run the demo into ``args.out``; returns the exit status."""
    from flexiclip.errors import InputError
    from flexiclip.train.config import load_config

    from flexiclip.commands.animate import animate_into, apply_threads

    apply_threads(args.threads)
    out = Path(args.out)
    earlier = (out / "config.yaml").exists()
    if earlier:
        if Path(load_config(out / "config.yaml").clipart).name != "pip.svg":
            raise InputError(f"{out} holds another run; give the demo an empty or earlier demo folder with --out")
    cfg = demo_config(out, args.steps, frames=args.frames, size=args.size)
    print(f"FlexiClip demo: animating the bundled character Pip ({cfg.frames} frames, {cfg.size} px, "
          f"{cfg.optim.steps} steps, CPU) into {out}/", file=sys.stderr)
    t0 = time.perf_counter()
    animate_into(out, cfg, replace=earlier, progress=True)  # an earlier demo is replaced as a whole
    print(f"done in {time.perf_counter() - t0:.0f} s: {out}/animation.gif, {out}/animation.mp4, "
          f"{out}/animation.svg (open in a browser), {out}/contact_sheet.png")
    return 0
