"""Mutation testing of the core modules with mutmut (``make mutation``; the ``mutation`` extra).

Run ``python -m benchmarks.mutation [MODULE ...]`` from the repository root; it prints one JSON
object::

    {"machine": {...}, "results": {"<module>": {"mutants": n, "killed": k, "survived": s,
                                               "score": k / n, "survivors": ["<mutant>", ...]}}}

Each module is mutated in its own scratch copy of the repository (``src``, ``tests``,
``pyproject.toml``; under ``--workdir``, default a temporary folder), with a ``[tool.mutmut]``
section that mutates that module only and runs the tests of :data:`TARGETS` against it (mutmut
runs, for each mutant, the tests that reach the mutated function). Nothing in the checkout is
changed. It is slow on 2 cores (minutes to tens of minutes a module), so it is a benchmark,
not a CI step; ``mutmut show <mutant>`` in the scratch copy prints a survivor's diff.
Survivors and why each is equivalent (or which test now kills it) are in benchmarks/README.md.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks._lib.machine import machine_info
from benchmarks._lib.report import print_json

REPO = Path(__file__).resolve().parent.parent

_PRESET_TESTS = ["tests/motion/presets", "tests/motion/test_presets.py",
                 "-k", "not cli and not framed_whole and not long_limb and not demo"]

#: Core module → the tests that guard it (the mutmut test selection).
TARGETS: dict[str, list[str]] = {
    "src/flexiclip/train/plateau.py": ["tests/train/test_plateau.py"],
    # (the truly concurrent CLI runs take a minute: the interleaved test covers the same rule)
    "src/flexiclip/runs/staging.py": ["tests/runs/test_swap_safety.py", "tests/runs/test_staging.py",
                                      "-k", "not concurrent"],
    # (the CLI runs, the framing run and the limb-choice test exercise other modules: ~10 s of CPU left)
    "src/flexiclip/motion/presets/limbs.py": _PRESET_TESTS,
    "src/flexiclip/motion/presets/whole_body.py": _PRESET_TESTS,
    "src/flexiclip/motion/cubic_spline.py": ["tests/motion/test_cubic_spline.py"],
    "src/flexiclip/deform/flip_free_refine.py": ["tests/deform/test_flip_free_refine.py"],
    "src/flexiclip/deform/handles.py": ["tests/deform"],
    "src/flexiclip/export/lottie/paint.py": ["tests/export/lottie/test_paint.py"],
}

_STATUS = re.compile(r"^\s*(?P<name>\S+):\s*(?P<status>[a-z ]+?)\s*$")


def _scratch_copy(module: str, tests: list[str], root: Path) -> Path:
    work = root / Path(module).stem
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "node_modules")
    for name in ("src", "tests", "benchmarks"):
        shutil.copytree(REPO / name, work / name, ignore=ignore)
    node = REPO / ".ci" / "node"
    if node.is_dir():  # the Lottie tests' npm tools, linked rather than copied
        (work / ".ci").mkdir()
        os.symlink(node, work / ".ci" / "node")
    toml = (REPO / "pyproject.toml").read_text(encoding="utf-8")
    toml += ("\n[tool.mutmut]\n"
             f'source_paths = ["src"]\nonly_mutate = ["{module}"]\n'
             f"pytest_add_cli_args_test_selection = {json.dumps(tests)}\n"
             'pytest_add_cli_args = ["-p", "no:cacheprovider", "-x", "-q"]\n'
             'also_copy = ["benchmarks", ".ci"]\n')
    (work / "pyproject.toml").write_text(toml, encoding="utf-8")
    return work


def mutate(module: str, tests: list[str], root: Path, jobs: int) -> dict:
    """mutmut's verdict on ``module`` against ``tests``: counts, score and the surviving mutants."""
    work = _scratch_copy(module, tests, root)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # the mutated copy, not the checkout
    env.update(OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    start = time.monotonic()
    run = subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children", str(jobs)], cwd=work, env=env,
                         capture_output=True, text=True)
    results = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], cwd=work, env=env,
                             capture_output=True, text=True)
    status: dict[str, str] = {}
    for line in results.stdout.splitlines():
        m = _STATUS.match(line)
        if m:
            status[m["name"]] = m["status"]
    killed = sum(s == "killed" for s in status.values())
    survivors = sorted(n for n, s in status.items() if s == "survived")
    scored = killed + len(survivors)
    return {"mutants": len(status), "killed": killed, "survived": len(survivors),
            "other": {s: sum(v == s for v in status.values()) for s in set(status.values()) - {"killed", "survived"}},
            "score": round(killed / scored, 3) if scored else None, "survivors": survivors,
            "seconds": round(time.monotonic() - start, 1), "workdir": str(work),
            "mutmut_exit": run.returncode,
            "mutmut_tail": run.stderr.strip().splitlines()[-3:] if run.returncode else []}


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("modules", nargs="*", help=f"modules to mutate (default all of: {', '.join(TARGETS)})")
    p.add_argument("--workdir", type=Path, default=None, help="where the scratch copies go (default: a temp folder)")
    p.add_argument("--jobs", type=int, default=1, help="mutants tested at once (default 1: a 2-core machine)")
    args = p.parse_args(argv)
    modules = args.modules or list(TARGETS)
    unknown = [m for m in modules if m not in TARGETS]
    if unknown:
        p.error(f"no test selection for {unknown}; add them to TARGETS in benchmarks/mutation.py")
    root = args.workdir or Path(tempfile.mkdtemp(prefix="flexiclip-mutation-"))
    print_json({"machine": machine_info(), "results": {m: mutate(m, TARGETS[m], root, args.jobs) for m in modules}})


if __name__ == "__main__":
    main()
