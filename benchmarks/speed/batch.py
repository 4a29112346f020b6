"""Overhead of ``flexiclip batch``: executors against the jobs' own run time.

Run ``python -m benchmarks.speed.batch [--jobs 4] [--steps 3] [--size 32] [--frames 4]
[--executors local,workers,ray]`` from the repository root; it prints one JSON object::

    {"machine": {...}, "config": {...}, "runs": [{"executor", "wall_s", "job_s", "overhead_s"}, ...],
     "rerun_skip_s": ...}

Each executor runs the same tiny keyframes jobs of the bundled Pip into a fresh
temporary folder (deleted afterwards): ``local`` (in-process, one after another),
``workers`` (``--workers 2`` worker processes from a forkserver), ``ray`` (a local
2-CPU Ray started and shut down by the command; skipped when Ray is absent).
``job_s`` is the sum of the jobs' own seconds (``summary.csv``); ``overhead_s`` =
``wall_s - job_s / parallel``: start-up (imports, Ray), scheduling and the
summary. ``rerun_skip_s`` is the wall time of rerunning the finished local batch
(every job skipped). The machine's load average is reported: on a shared machine
the numbers move with it.
"""

from __future__ import annotations

import argparse
import csv
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks._lib.machine import machine_info
from benchmarks._lib.paths import EXAMPLES
from benchmarks._lib.report import print_json


def write_jobs(folder: Path, n: int, steps: int, size: int, frames: int) -> Path:
    for name in ("pip.svg", "pip_rig.json", "pip_cheer_keyframes.json"):
        shutil.copy(EXAMPLES / name, folder / name)
    path = folder / "jobs.csv"
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["name", "clipart", "guidance", "keyframes", "frames", "size", "steps", "seed"])
        for i in range(n):
            w.writerow([f"job{i}", "pip.svg", "keyframes", "pip_cheer_keyframes.json", frames, size, steps, i])
    return path


def run_batch(jobs: Path, out: Path, extra: list[str]) -> tuple[float, float]:
    cmd = [sys.executable, "-m", "flexiclip.cli", "batch", str(jobs), "--out", str(out), "--device", "cpu",
           "--no-progress", *extra]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"batch failed ({proc.returncode}): {proc.stderr.strip().splitlines()[-1:]}")
    with (out / "summary.csv").open() as f:
        job_s = sum(float(r["seconds"]) for r in csv.DictReader(f))
    return wall, job_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=4)
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--size", type=int, default=32)
    ap.add_argument("--frames", type=int, default=4)
    ap.add_argument("--executors", default="local,workers,ray")
    a = ap.parse_args()
    executors = {"local": (["--cpus-per-job", "1"], 1), "workers": (["--workers", "2", "--cpus-per-job", "1"], 2),
                 "ray": (["--executor", "ray", "--workers", "2", "--cpus-per-job", "1"], 2)}
    runs = []
    rerun = None
    with tempfile.TemporaryDirectory(prefix="flexiclip-bench-batch-") as tmp:
        jobs = write_jobs(Path(tmp), a.jobs, a.steps, a.size, a.frames)
        for name in a.executors.split(","):
            if name == "ray":
                try:
                    import ray  # noqa: F401
                except ImportError:
                    runs.append({"executor": "ray", "skipped": "ray not installed"})
                    continue
            extra, parallel = executors[name]
            out = Path(tmp) / f"out_{name}"
            wall, job_s = run_batch(jobs, out, extra)
            runs.append({"executor": name, "wall_s": round(wall, 2), "job_s": round(job_s, 2),
                         "overhead_s": round(wall - job_s / parallel, 2)})
            if name == "local":
                rerun = round(run_batch(jobs, out, extra)[0], 2)
    print_json({
        "machine": machine_info(),
        "config": {"jobs": a.jobs, "steps": a.steps, "size": a.size, "frames": a.frames,
                   "threads_per_job": 1},
        "runs": runs, "rerun_skip_s": rerun,
    })

if __name__ == "__main__":
    main()
