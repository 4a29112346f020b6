"""Wall time of a whole ``flexiclip animate`` command, a git ref's code beside the tree's (prints JSON).

Issue 12's side-by-side timing: the same command (Pip, the bundled cheering key
poses, 24 frames at 256², 30 steps, ``--threads 1``) run with the library code of
``REF`` (``git archive`` into a temporary folder, :mod:`benchmarks._lib.compare`) and of
the working tree, in alternating subprocesses (ref, tree, ref, tree, ...), each into a
fresh folder.
Wall time counts everything the user waits for: start-up and imports, building
the mesh and solver, the optimisation and every export. Reports each run, the
medians and their ratio, in wall seconds and in CPU seconds of the run (user +
system; on a loaded machine the steadier figure).

Usage::

    python -m benchmarks.speed.command [--compare 35ec7d2] [--repeats 2] [--steps 30] [--keyframes FILE]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks._lib.compare import TREE_SRC, alternate, library_env, medians
from benchmarks._lib.paths import EXAMPLES
from benchmarks._lib.report import print_json


def timed_command(src: Path, out: Path, args: argparse.Namespace) -> tuple[float, float]:
    """Wall and CPU seconds (user + system) of one ``flexiclip animate`` run importing ``flexiclip`` from ``src``."""
    cmd = [sys.executable, "-c", "import sys; from flexiclip.cli import main; sys.exit(main())", "animate",
           str(EXAMPLES / "pip.svg"), "--guidance", "keyframes", "--keyframes", str(args.keyframes),
           "--frames", "24", "--size", "256", "--steps", str(args.steps), "--threads", "1", "--no-progress",
           "--out", str(out)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, env=library_env(src), check=True, capture_output=True, cwd=tempfile.gettempdir())
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--compare", default="35ec7d2", metavar="REF", help="git ref timed beside the tree")
    ap.add_argument("--repeats", type=int, default=2, help="alternating pairs of runs")
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--keyframes", type=Path, default=EXAMPLES / "pip_cheer_keyframes.json")
    args = ap.parse_args()
    cpu: dict[str, list[float]] = {"ref": [], "tree": []}

    def measure(src: Path, out: Path) -> float:
        wall, seconds = timed_command(src, out, args)
        cpu["tree" if src == TREE_SRC else "ref"].append(round(seconds, 2))
        return round(wall, 2)

    runs = alternate(args.compare, args.repeats, measure)
    ref, tree = medians(runs)
    ref_cpu, tree_cpu = medians(cpu)
    print_json({"ref": args.compare, "steps": args.steps, "cpus": os.cpu_count(),
                "load_average": [round(x, 2) for x in os.getloadavg()],
                "ref_wall_s": ref, "tree_wall_s": tree, "speedup": round(ref / tree, 3),
                "ref_runs": runs["ref"], "tree_runs": runs["tree"],
                # CPU seconds of the run (user + system): what a loaded machine skews least
                "ref_cpu_s": ref_cpu, "tree_cpu_s": tree_cpu, "cpu_speedup": round(ref_cpu / tree_cpu, 3),
                "ref_cpu_runs": cpu["ref"], "tree_cpu_runs": cpu["tree"]})


if __name__ == "__main__":
    main()
