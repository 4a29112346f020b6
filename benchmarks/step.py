"""Time per optimisation step of ``flexiclip animate`` (prints JSON).

Measures one full step (motion → render → guidance → losses → backward → Adam)
on the bundled character at 24 frames, 256², for
  * ``target``: the analytic Gaussian target prior (no network: the chain's own cost),
  * ``tiny-sds``: the tiny random text-to-video stack (SDS + flow loss).

Usage: ``python benchmarks/step.py [--frames 24] [--size 256] [--steps 5] [--threads N] [--model ID_OR_FOLDER]``
(``--model`` adds a row for a real text-to-video model, e.g. on a GPU machine).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import torch

from flexiclip.commands.demo import example_path
from flexiclip.train.components import build_components
from flexiclip.train.config import RunConfig
from flexiclip.train.trainer import Trainer


def time_steps(cfg: RunConfig, steps: int) -> dict:
    """Median seconds per step after one warm-up step, plus peak CUDA memory if any."""
    comps = build_components(cfg)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(cfg, comps, Path(tmp))
        trainer.train_step()  # warm-up (allocations, lazy factorisations)
        if comps.device.type == "cuda":
            torch.cuda.synchronize()
            torch.cuda.reset_peak_memory_stats()
        times = []
        for _ in range(steps):
            t0 = time.perf_counter()
            trainer.train_step()
            if comps.device.type == "cuda":
                torch.cuda.synchronize()
            times.append(time.perf_counter() - t0)
    row = {"seconds_per_step": statistics.median(times), "min": min(times), "max": max(times),
           "faces": comps.mesh.num_faces, "device": str(comps.device)}
    if comps.device.type == "cuda":
        row["peak_gpu_memory_gb"] = torch.cuda.max_memory_allocated() / 1e9
    return row


def base_config(frames: int, size: int, device: str) -> RunConfig:
    cfg = RunConfig(clipart=str(example_path("pip.svg")), prompt="a boy waves hello", frames=frames, size=size,
                    device=device, guidance="keyframes", keyframes=str(example_path("pip_cheer_keyframes.json")))
    cfg.render.size = size
    return cfg


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=24)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--device", default="auto")
    ap.add_argument("--threads", type=int, default=0, help="torch CPU threads (0: torch's default)")
    ap.add_argument("--model", default=None, help="also time this text-to-video model (hub id or folder)")
    args = ap.parse_args()
    if args.threads > 0:
        torch.set_num_threads(args.threads)
    result: dict = {"machine": {"cpus": os.cpu_count(), "torch_threads": torch.get_num_threads(),
                                "torch": torch.__version__, "python": platform.python_version(),
                                "cuda": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None},
                    "frames": args.frames, "size": args.size}
    cfg = base_config(args.frames, args.size, args.device)
    result["target"] = time_steps(cfg, args.steps)
    cfg = base_config(args.frames, args.size, args.device)
    cfg.guidance, cfg.model = "sds", "tiny-random"
    result["tiny-sds"] = time_steps(cfg, args.steps)
    if args.model:
        cfg = base_config(args.frames, args.size, args.device)
        cfg.guidance, cfg.model = "sds", args.model
        result[f"sds:{args.model}"] = time_steps(cfg, args.steps)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
