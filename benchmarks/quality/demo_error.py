"""The demo's final error to its ARAP target, and its wall time (prints JSON).

Runs ``flexiclip demo``'s configuration (Pip, 24 frames at 256², the keyframes prior)
with the bundled wave or cheering key poses, then renders the exported ``meshes.npz`` at
256 px and compares it with the ARAP target video of the same key poses: the mean
absolute difference over frames, pixels and RGB channels (0–255), overall and per frame.
The cheering key poses were the demo of commit ``35ec7d2`` (issue 12's reference).

Usage::

    python -m benchmarks.quality.demo_error [--keys wave|cheer] [--set optim.pin_key_poses=false ...]
        [--threads 1] [--out runs/demo_error]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from benchmarks._lib.harness import apply_overrides
from benchmarks._lib.report import print_json
from flexiclip.commands.demo import demo_config
from flexiclip.examples import example_path
from flexiclip.render.mesh_renderer import MeshRenderer
from flexiclip.train.animate import animate
from flexiclip.train.components import build_components, keyframes_target_video

KEYS = {"wave": "pip_wave_keyframes.json", "cheer": "pip_cheer_keyframes.json"}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--keys", choices=sorted(KEYS), default="wave")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="RunConfig override, e.g. optim.plateau_patience=0 (repeatable)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", default="runs/demo_error")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    out = Path(args.out) / args.keys
    cfg = demo_config(out)
    cfg.keyframes = str(example_path(KEYS[args.keys]))
    apply_overrides(cfg, args.overrides)
    start = time.perf_counter()
    result = animate(cfg, progress=False)
    seconds = time.perf_counter() - start
    c = build_components(cfg)
    renderer = MeshRenderer.from_clipart(c.clipart, c.mesh, cfg.render)
    target = keyframes_target_video(c.key_poses.in_betweens(cfg.frames), c.mesh, renderer, torch.device("cpu"))
    vertices = torch.as_tensor(np.load(out / "meshes.npz")["vertices"], dtype=torch.float32)
    with torch.no_grad():
        per_frame = (renderer(vertices).rgb - target).abs().mean(dim=(1, 2, 3)) * 255
    print_json({
        "keys": args.keys, "overrides": args.overrides, "steps": result.steps_done,
        "seconds": round(seconds, 1), "final_loss": round(result.final_losses.get("total", float("nan")), 5),
        "error": round(float(per_frame.mean()), 3), "error_per_frame": [round(float(e), 2) for e in per_frame],
        "threads": args.threads,
    }, indent=1)


if __name__ == "__main__":
    main()
