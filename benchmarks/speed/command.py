"""Wall time of a whole ``flexiclip animate`` command, a git ref's code beside the tree's (prints JSON).

Issue 12's side-by-side timing: the same command (Pip, the bundled cheering key
poses, 24 frames at 256², 30 steps, ``--threads 1``) run with the library code of
``REF`` (``git archive`` into a temporary folder) and of the working tree, in
alternating subprocesses (ref, tree, ref, tree, ...), each into a fresh folder.
Wall time counts everything the user waits for: start-up and imports, building
the mesh and solver, the optimisation and every export. Reports each run, the
medians and their ratio.

Usage::

    python benchmarks/command.py [--compare 35ec7d2] [--repeats 2] [--steps 30] [--keyframes FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "src" / "flexiclip" / "examples"


def extract_ref(ref: str, into: Path) -> Path:
    """``git archive REF`` of this repository unpacked into ``into``; returns its ``src``."""
    archive = subprocess.run(["git", "-C", str(REPO), "archive", ref], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into / "src"


def timed_command(src: Path, out: Path, args: argparse.Namespace) -> float:
    """Seconds of wall time of one ``flexiclip animate`` run importing ``flexiclip`` from ``src``."""
    cmd = [sys.executable, "-c", "import sys; from flexiclip.cli import main; sys.exit(main())", "animate",
           str(EXAMPLES / "pip.svg"), "--guidance", "keyframes", "--keyframes", str(args.keyframes),
           "--frames", "24", "--size", "256", "--steps", str(args.steps), "--threads", "1", "--no-progress",
           "--out", str(out)]
    env = dict(os.environ, PYTHONPATH=str(src))
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, capture_output=True, cwd=tempfile.gettempdir())
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--compare", default="35ec7d2", metavar="REF", help="git ref timed beside the tree")
    ap.add_argument("--repeats", type=int, default=2, help="alternating pairs of runs")
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--keyframes", type=Path, default=EXAMPLES / "pip_cheer_keyframes.json")
    args = ap.parse_args()
    runs: dict[str, list[float]] = {"ref": [], "tree": []}
    with tempfile.TemporaryDirectory() as tmp:
        ref_src = extract_ref(args.compare, Path(tmp))
        for i in range(args.repeats):
            for key, src in (("ref", ref_src), ("tree", REPO / "src")):
                runs[key].append(round(timed_command(src, Path(tmp) / f"{key}_{i}", args), 2))
    ref, tree = statistics.median(runs["ref"]), statistics.median(runs["tree"])
    print(json.dumps({"ref": args.compare, "steps": args.steps, "cpus": os.cpu_count(),
                      "load_average": [round(x, 2) for x in os.getloadavg()],
                      "ref_wall_s": ref, "tree_wall_s": tree, "speedup": round(ref / tree, 3),
                      "ref_runs": runs["ref"], "tree_runs": runs["tree"]}, indent=2))


if __name__ == "__main__":
    main()
