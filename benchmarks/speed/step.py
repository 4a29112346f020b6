"""Time per optimisation step of ``flexiclip animate`` (prints JSON).

Measures one full step (motion → render → guidance → losses → backward → Adam)
on the bundled character at 24 frames, 256², for
  * ``target``: the keyframes / target prior (no network: the chain's own cost),
  * ``tiny-sds``: the tiny random text-to-video stack (SDS + flow loss).

Usage (from the repository root)::

    python -m benchmarks.speed.step [--frames 24] [--size 256] [--steps 5] [--threads N]
        [--train-size 0] [--face-budget] [--model ID_OR_FOLDER] [--compare REF [--repeats 5]]

``--train-size 0`` (the default) optimises at ``--size``, as an old library without
``--train-size`` does; the mesh keeps the old density (``MeshConfig.face_budget`` off)
unless ``--face-budget``: identical work, the same mesh.

``--model`` adds a row for a real text-to-video model with seconds and peak
memory per stage (encode, unet, backward, motion, render; peak RSS on the CPU,
peak allocated GPU memory on CUDA). ``--compare REF`` times the ``target`` row
of a git ref's library code (extracted with ``git archive`` into a temporary
folder, :mod:`benchmarks._lib.compare`) beside the working tree's, in alternating
subprocesses (this script with ``--worker``, importing ``flexiclip`` from either
``src``), and reports both medians and their ratio.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

# --compare runs this module against an older library too: import from flexiclip only
# names that 35ec7d2 has as well (the example files are found beside the package).
import flexiclip
from benchmarks._lib.compare import TREE_SRC, alternate, library_env, medians
from benchmarks._lib.machine import machine_info
from benchmarks._lib.report import print_json
from benchmarks._lib.timing import StageTimer, peak_rss_gb, staged_step
from flexiclip.train.components import build_components
from flexiclip.train.config import RunConfig
from flexiclip.train.trainer import Trainer

STAGES = ("motion", "render", "encode", "unet", "backward")


def example_file(name: str) -> Path:
    """A bundled example file of the imported ``flexiclip`` (the tree's or the ref's)."""
    return Path(flexiclip.__file__).resolve().parent / "examples" / name


def time_steps(cfg: RunConfig, steps: int, stages: bool = False) -> dict:
    """Median seconds per step after one warm-up step, plus peak CUDA memory if any."""
    comps = build_components(cfg)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(cfg, comps, Path(tmp))
        trainer.train_step()  # warm-up (allocations, lazy factorisations)
        if comps.device.type == "cuda":
            torch.cuda.synchronize()
            torch.cuda.reset_peak_memory_stats()
        times, cpu = [], []
        for _ in range(steps):
            t0, c0 = time.perf_counter(), time.process_time()
            trainer.train_step()
            if comps.device.type == "cuda":
                torch.cuda.synchronize()
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        # CPU seconds of the process: with one torch thread, the figure a loaded machine skews least
        row = {"seconds_per_step": statistics.median(times), "min": min(times), "max": max(times),
               "cpu_seconds_per_step": statistics.median(cpu),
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


def base_config(frames: int, size: int, device: str, train_size: int = 0, same_mesh: bool = True) -> RunConfig:
    """The issue's chain: Pip, the cheering key poses; ``train_size`` 0 renders at ``size``.

    ``train_size = 0`` is the identical work of an older library without
    ``--train-size`` (which always renders at ``size``); a library that has it is
    told so, otherwise its default (128) would make the step cheaper. ``same_mesh``
    turns off the mesh density rule (``MeshConfig.face_budget``), which meshes Pip
    with half the faces of the old library.
    """
    cfg = RunConfig(clipart=str(example_file("pip.svg")), prompt="a boy waves hello", frames=frames, size=size,
                    device=device, guidance="keyframes", keyframes=str(example_file("pip_cheer_keyframes.json")))
    cfg.render.size = size
    if hasattr(cfg, "train_size"):
        cfg.train_size = train_size or None
    if same_mesh and hasattr(cfg.mesh, "face_budget"):  # the old library's mesh density
        cfg.mesh.face_budget = None
    return cfg


def worker_row(src: Path, args: argparse.Namespace) -> dict:
    """Time the target row in a subprocess whose ``flexiclip`` is imported from ``src``."""
    cmd = [sys.executable, "-m", "benchmarks.speed.step", "--worker", "--frames", str(args.frames),
           "--size", str(args.size), "--steps", str(args.steps), "--threads", str(args.threads),
           "--device", args.device, "--train-size", str(args.train_size)]
    cmd += ["--face-budget"] if args.face_budget else []
    out = subprocess.run(cmd, env=library_env(src), check=True, capture_output=True, text=True,
                         cwd=tempfile.gettempdir())
    return json.loads(out.stdout)


def compare(args: argparse.Namespace) -> dict:
    """Interleaved target-row timings of ``args.compare`` and of the working tree."""
    cpu: dict[str, list[float]] = {"ref": [], "tree": []}

    def measure(src: Path, _out: Path) -> float:
        row = worker_row(src, args)
        cpu["tree" if src == TREE_SRC else "ref"].append(row["cpu_seconds_per_step"])
        return float(row["seconds_per_step"])

    runs = alternate(args.compare, args.repeats, measure)
    ref, tree = medians(runs)
    ref_cpu, tree_cpu = medians(cpu)
    return {"ref": args.compare, "ref_seconds_per_step": ref, "tree_seconds_per_step": tree,
            "speedup": ref / tree, "ref_runs": runs["ref"], "tree_runs": runs["tree"],
            "ref_cpu_seconds_per_step": ref_cpu, "tree_cpu_seconds_per_step": tree_cpu,
            "cpu_speedup": ref_cpu / tree_cpu, "ref_cpu_runs": cpu["ref"], "tree_cpu_runs": cpu["tree"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=24)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--device", default="auto")
    ap.add_argument("--train-size", type=int, default=0,
                    help="render size of the optimisation (0, the default: --size, the old library's identical work)")
    ap.add_argument("--threads", type=int, default=0, help="torch CPU threads (0: torch's default)")
    ap.add_argument("--face-budget", action="store_true",
                    help="mesh with the tree's density rule (default: the old library's density, the same mesh)")
    ap.add_argument("--model", default=None, help="also time this text-to-video model (hub id or folder)")
    ap.add_argument("--compare", default=None, metavar="REF", help="also time git REF's code beside the tree")
    ap.add_argument("--repeats", type=int, default=5, help="alternating repetitions of --compare")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.threads > 0:
        torch.set_num_threads(args.threads)
    if args.worker:  # one target row, for --compare (may run an older library)
        cfg = base_config(args.frames, args.size, args.device, args.train_size, not args.face_budget)
        print(json.dumps(time_steps(cfg, args.steps)))
        return
    result: dict = {"machine": machine_info(), "frames": args.frames, "size": args.size,
                    "train_size": args.train_size, "face_budget": args.face_budget}
    cfg = base_config(args.frames, args.size, args.device, args.train_size, not args.face_budget)
    result["target"] = time_steps(cfg, args.steps)
    cfg = base_config(args.frames, args.size, args.device, args.train_size, not args.face_budget)
    cfg.guidance, cfg.model, cfg.keyframes = "sds", "tiny-random", None
    result["tiny-sds"] = time_steps(cfg, args.steps, stages=True)
    if args.model:
        cfg = base_config(args.frames, args.size, args.device, args.train_size, not args.face_budget)
        cfg.guidance, cfg.model, cfg.keyframes = "sds", args.model, None
        result[f"sds:{args.model}"] = time_steps(cfg, args.steps, stages=True)
    if args.compare:
        result["compare"] = compare(args)
    print_json(result)


if __name__ == "__main__":
    main()
