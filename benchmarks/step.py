"""Time per optimisation step of ``flexiclip animate`` (prints JSON).

Measures one full step (motion → render → guidance → losses → backward → Adam)
on the bundled character at 24 frames, 256², for
  * ``target``: the keyframes / target prior (no network: the chain's own cost),
  * ``tiny-sds``: the tiny random text-to-video stack (SDS + flow loss).

Usage::

    python benchmarks/step.py [--frames 24] [--size 256] [--steps 5] [--threads N]
        [--model ID_OR_FOLDER] [--compare REF [--repeats 5]]

``--model`` adds a row for a real text-to-video model with seconds and peak
memory per stage (encode, unet, backward, motion, render; peak RSS on the CPU,
peak allocated GPU memory on CUDA). ``--compare REF`` times the ``target`` row
of a git ref's library code (extracted with ``git archive`` into a temporary
folder) beside the working tree's, in alternating subprocesses, and reports
both medians and their ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator

import torch

from flexiclip.examples import example_path
from flexiclip.train.components import build_components
from flexiclip.train.config import RunConfig
from flexiclip.train.trainer import Trainer

REPO = Path(__file__).resolve().parents[1]
STAGES = ("motion", "render", "encode", "unet", "backward")


def peak_rss_gb() -> float:
    """Peak resident set size of this process so far (GB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6


class StageTimer:
    """Seconds and peak memory per stage of a step, by wrapping the components' methods.

    ``motion`` (the posing chain), ``render`` (every renderer call), ``encode`` (VAE
    encodes, video SDS only), ``unet`` (noise predictions) and ``backward``.
    Peak memory is the process's peak RSS after the stage on the CPU (it only
    grows) and the peak allocated GPU memory during the stage on CUDA.
    """

    def __init__(self, device: torch.device) -> None:
        self.device = device
        self.seconds: dict[str, float] = {}
        self.peak_gb: dict[str, float] = {}

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        cuda = self.device.type == "cuda"
        if cuda:
            torch.cuda.synchronize()
            torch.cuda.reset_peak_memory_stats()
        t0 = time.perf_counter()
        try:
            yield
        finally:
            if cuda:
                torch.cuda.synchronize()
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0
            peak = torch.cuda.max_memory_allocated() / 1e9 if cuda else peak_rss_gb()
            self.peak_gb[name] = max(self.peak_gb.get(name, 0.0), peak)

    def wrap(self, obj: Any, attr: str, name: str) -> None:
        fn: Callable[..., Any] = getattr(obj, attr)

        def timed(*args: Any, **kwargs: Any) -> Any:
            with self.stage(name):
                return fn(*args, **kwargs)

        setattr(obj, attr, timed)


def staged_step(trainer: Trainer, timer: StageTimer) -> None:
    """One training step with the backward timed as its own stage."""
    losses = trainer.losses()
    trainer.optimizer.zero_grad(set_to_none=True)
    with timer.stage("backward"):
        losses["total"].backward()
    trainer.optimizer.step()


def time_steps(cfg: RunConfig, steps: int, stages: bool = False) -> dict:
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
               "faces": comps.mesh.num_faces, "device": str(comps.device),
               "train_size": int(comps.renderer.size)}
        if comps.device.type == "cuda":
            row["peak_gpu_memory_gb"] = torch.cuda.max_memory_allocated() / 1e9
        if stages:
            timer = StageTimer(comps.device)
            timer.wrap(comps, "motion", "motion")
            timer.wrap(comps, "renderer", "render")
            if hasattr(comps.guidance, "encode"):
                timer.wrap(comps.guidance, "encode", "encode")
                timer.wrap(comps.guidance, "predict_noise", "unet")
            staged_step(trainer, timer)
            row["stages_seconds"] = {k: round(v, 4) for k, v in timer.seconds.items()}
            row["stages_peak_memory_gb"] = {k: round(v, 3) for k, v in timer.peak_gb.items()}
            row["peak_rss_gb"] = round(peak_rss_gb(), 3)
    return row


def base_config(frames: int, size: int, device: str) -> RunConfig:
    cfg = RunConfig(clipart=str(example_path("pip.svg")), prompt="a boy waves hello", frames=frames, size=size,
                    device=device, guidance="keyframes", keyframes=str(example_path("pip_cheer_keyframes.json")))
    return cfg


def machine() -> dict:
    return {"cpus": os.cpu_count(), "torch_threads": torch.get_num_threads(), "torch": torch.__version__,
            "python": platform.python_version(),
            "cuda": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None}


def extract_ref(ref: str, into: Path) -> Path:
    """``git archive REF`` of this repository unpacked into ``into``; returns its ``src``."""
    archive = subprocess.run(["git", "-C", str(REPO), "archive", ref], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into / "src"


def worker_row(src: Path, args: argparse.Namespace) -> dict:
    """Time the target row in a subprocess whose ``flexiclip`` is imported from ``src``."""
    env = dict(os.environ, PYTHONPATH=str(src))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--frames", str(args.frames),
           "--size", str(args.size), "--steps", str(args.steps), "--threads", str(args.threads),
           "--device", args.device]
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True, cwd=tempfile.gettempdir())
    return json.loads(out.stdout)


def compare(args: argparse.Namespace) -> dict:
    """Interleaved target-row timings of ``args.compare`` and of the working tree."""
    runs: dict[str, list[float]] = {"ref": [], "tree": []}
    with tempfile.TemporaryDirectory() as tmp:
        ref_src = extract_ref(args.compare, Path(tmp))
        for _ in range(args.repeats):
            for key, src in (("ref", ref_src), ("tree", REPO / "src")):
                runs[key].append(worker_row(src, args)["seconds_per_step"])
    ref, tree = statistics.median(runs["ref"]), statistics.median(runs["tree"])
    return {"ref": args.compare, "ref_seconds_per_step": ref, "tree_seconds_per_step": tree,
            "speedup": ref / tree, "ref_runs": runs["ref"], "tree_runs": runs["tree"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=24)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--device", default="auto")
    ap.add_argument("--threads", type=int, default=0, help="torch CPU threads (0: torch's default)")
    ap.add_argument("--model", default=None, help="also time this text-to-video model (hub id or folder)")
    ap.add_argument("--compare", default=None, metavar="REF", help="also time git REF's code beside the tree")
    ap.add_argument("--repeats", type=int, default=5, help="alternating repetitions of --compare")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.threads > 0:
        torch.set_num_threads(args.threads)
    if args.worker:  # one target row, for --compare (may run an older library)
        print(json.dumps(time_steps(base_config(args.frames, args.size, args.device), args.steps)))
        return
    result: dict = {"machine": machine(), "frames": args.frames, "size": args.size}
    cfg = base_config(args.frames, args.size, args.device)
    result["target"] = time_steps(cfg, args.steps)
    cfg = base_config(args.frames, args.size, args.device)
    cfg.guidance, cfg.model = "sds", "tiny-random"
    result["tiny-sds"] = time_steps(cfg, args.steps, stages=True)
    if args.model:
        cfg = base_config(args.frames, args.size, args.device)
        cfg.guidance, cfg.model = "sds", args.model
        result[f"sds:{args.model}"] = time_steps(cfg, args.steps, stages=True)
    if args.compare:
        result["compare"] = compare(args)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
