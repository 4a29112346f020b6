"""Wall time of ``flexiclip export`` (every animation file of a finished run), a git ref's code beside the tree's.

The writers of a run folder, cold, as a user waits for them. The command of
:mod:`benchmarks.speed.command` (Pip, the bundled cheering key poses, 24 frames at 256²,
30 steps, ``--threads 1``) is run once with the tree's code. Then ``flexiclip export`` rebuilds
its GIF, MP4, WebP, SVG and Lottie files and its PNG and SVG frames, each time in a fresh copy
of the run. The ref's code and the tree's alternate (ref, tree, ref, tree, ...), in subprocesses
that import ``flexiclip`` from each. Reports the writers' seconds (``write_exports``, every file
from the drawn frames) of each run, the medians and their ratio, and the whole command's wall and
CPU seconds (user + system, the ffmpeg child's included).

Usage::

    python -m benchmarks.speed.writers [--compare b5d1a5d] [--repeats 4]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks._lib.compare import TREE_SRC, alternate, library_env, medians
from benchmarks._lib.paths import EXAMPLES
from benchmarks._lib.report import print_json

CLI = "import sys; from flexiclip.cli import main; sys.exit(main())"
#: ``flexiclip export`` with its ``write_exports`` call timed (printed to standard error as ``WRITERS s``).
TIMED_EXPORT = (
    "import sys, time\n"
    "import flexiclip.runs.write as write\n"
    "inner = write.write_exports\n"
    "def timed(*args, **kwargs):\n"
    "    t0 = time.perf_counter()\n"
    "    out = inner(*args, **kwargs)\n"
    "    print('WRITERS', time.perf_counter() - t0, file=sys.stderr)\n"
    "    return out\n"
    "write.write_exports = timed\n"
    "from flexiclip.cli import run_command\n"
    "sys.exit(run_command(['export', sys.argv[1], '--threads', '1']))\n")


def make_run(out: Path) -> None:
    """The command's run, made once with the tree's code."""
    cmd = [sys.executable, "-c", CLI, "animate", str(EXAMPLES / "pip.svg"), "--guidance", "keyframes",
           "--keyframes", str(EXAMPLES / "pip_cheer_keyframes.json"), "--frames", "24", "--size", "256",
           "--steps", "30", "--threads", "1", "--no-progress", "--out", str(out)]
    subprocess.run(cmd, env=library_env(TREE_SRC), check=True, capture_output=True, cwd=tempfile.gettempdir())


def timed_export(src: Path, run: Path, out: Path) -> tuple[float, float, float]:
    """Wall seconds of ``flexiclip export`` on a fresh copy ``out`` of ``run`` (importing from ``src``), of its
    writers (``write_exports``: every animation file, the frames drawn before it), and its CPU seconds."""
    shutil.copytree(run, out)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", TIMED_EXPORT, str(out)], env=library_env(src), check=True,
                          capture_output=True, text=True, cwd=tempfile.gettempdir())
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    writers = float(next(line.split()[1] for line in done.stderr.splitlines() if line.startswith("WRITERS ")))
    return wall, writers, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--compare", default="b5d1a5d", metavar="REF",
                    help="git ref timed beside the tree (default: the last one with the writers in threads)")
    ap.add_argument("--repeats", type=int, default=4, help="alternating pairs of runs")
    args = ap.parse_args()
    cpu: dict[str, list[float]] = {"ref": [], "tree": []}
    walls: dict[str, list[float]] = {"ref": [], "tree": []}
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        make_run(run)

        def measure(src: Path, out: Path) -> float:
            wall, writers, seconds = timed_export(src, run, out)
            key = "tree" if src == TREE_SRC else "ref"
            cpu[key].append(round(seconds, 2))
            walls[key].append(round(wall, 3))
            return round(writers, 3)

        runs = alternate(args.compare, args.repeats, measure)
    ref, tree = medians(runs)
    ref_wall, tree_wall = medians(walls)
    ref_cpu, tree_cpu = medians(cpu)
    print_json({"ref": args.compare, "cpus": os.cpu_count(), "load_average": [round(x, 2) for x in os.getloadavg()],
                "ref_writers_s": ref, "tree_writers_s": tree, "speedup": round(ref / tree, 3),
                "ref_writers_runs": runs["ref"], "tree_writers_runs": runs["tree"],
                "ref_wall_s": ref_wall, "tree_wall_s": tree_wall, "wall_speedup": round(ref_wall / tree_wall, 3),
                "ref_cpu_s": ref_cpu, "tree_cpu_s": tree_cpu, "cpu_speedup": round(ref_cpu / tree_cpu, 3)})


if __name__ == "__main__":
    main()
