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
``--recheck --workdir DIR`` re-runs an earlier run's survivors in ``DIR`` against the current
tests (new tests kill some), without mutating again.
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

_DEFORMER_TESTS = ["tests/deform/test_handles.py", "tests/deform/test_poisson_solver.py", "tests/deform/test_arap.py",
                   "tests/deform/test_arap_parts.py", "tests/deform/test_poisson_solver_inputs.py",
                   "tests/deform/test_sparse_cholesky.py",
                   "tests/mesh/test_handle_targets.py"]

#: Core module → the tests that guard it (the mutmut test selection).
TARGETS: dict[str, list[str]] = {
    "src/flexiclip/train/plateau.py": ["tests/train/test_plateau.py"],
    # (the truly concurrent CLI runs take a minute: the interleaved test covers the same rule)
    "src/flexiclip/runs/staging.py": ["tests/runs/test_swap_safety.py", "tests/runs/test_staging.py",
                                      "-k", "not concurrent"],
    # (the CLI runs, the framing run and the limb-choice test exercise other modules: ~10 s of CPU left)
    "src/flexiclip/motion/presets/limbs.py": _PRESET_TESTS,
    # (and without the every-rig bone check, 4.4 s a mutant: the semantic checks walk, jump and sway on
    # the bundled humans and the dog, and tests/motion/presets/test_whole_body.py's figure, guard it)
    "src/flexiclip/motion/presets/whole_body.py": [*_PRESET_TESTS[:-1], _PRESET_TESTS[-1] + " and not every_preset"],
    "src/flexiclip/motion/cubic_spline.py": ["tests/motion/test_cubic_spline.py"],
    "src/flexiclip/deform/flip_free_refine.py": ["tests/deform/test_flip_free_refine.py",
                                                "tests/deform/test_flip_free_refine_steps.py"],
    # (the deformers' own tests, ~2 s: tests/deform/test_flip_free_refine.py's girl runs take ~25 s and reach
    # the deformers only through their rest solves)
    "src/flexiclip/deform/handles.py": _DEFORMER_TESTS,
    "src/flexiclip/deform/poisson_solver.py": _DEFORMER_TESTS,
    "src/flexiclip/deform/sparse_cholesky.py": _DEFORMER_TESTS,
    "src/flexiclip/deform/arap.py": _DEFORMER_TESTS,
    "src/flexiclip/export/lottie/paths.py": ["tests/export/lottie/test_paths.py",
                                             "tests/export/lottie/test_paths_items.py"],
    # (clip paths and luma mattes are checked by rendering: rlottie against resvg)
    "src/flexiclip/export/lottie/clip.py": ["tests/export/lottie/test_paint.py", "tests/export/lottie/test_clip.py"],
    "src/flexiclip/export/lottie/paint.py": ["tests/export/lottie/test_paint.py",
                                             "tests/export/lottie/test_paint_items.py"],
    "src/flexiclip/motion/bezier.py": ["tests/motion/test_bezier.py"],
    "src/flexiclip/motion/bezier_spline.py": ["tests/motion/test_bezier_spline.py"],
    "src/flexiclip/motion/monotone_spline.py": ["tests/motion/test_monotone_spline.py"],
    "src/flexiclip/motion/spline_knots.py": ["tests/motion/test_spline_knots.py",
                                             "tests/motion/test_monotone_spline.py",
                                             "tests/motion/test_cubic_spline.py"],
    "src/flexiclip/motion/clip_time.py": ["tests/motion/test_clip_time.py", "tests/motion/test_bezier.py"],
    "src/flexiclip/motion/pose_angles.py": ["tests/motion/test_pose_angles.py"],
    "src/flexiclip/motion/euler_integration.py": ["tests/motion/test_euler_integration.py"],
    "src/flexiclip/motion/temporal_features.py": ["tests/motion/test_temporal_features.py",
                                                  "tests/motion/test_temporal_correction.py"],
    "src/flexiclip/motion/temporal_correction.py": ["tests/motion/test_temporal_correction.py",
                                                    "tests/motion/test_temporal_correction_inputs.py"],
    # (before tests/motion/test_arap_motion.py only the CLI runs of tests/commands/test_animate.py reached it)
    "src/flexiclip/motion/arap_motion.py": ["tests/motion/test_arap_motion.py"],
    "src/flexiclip/motion/trajectory_mlp.py": ["tests/motion/test_trajectory_mlp.py", "tests/motion/test_bezier.py",
                                              "tests/motion/test_bezier_spline.py",
                                              "tests/guidance/test_keypoint_loss.py"],
    "src/flexiclip/motion/motion_model.py": ["tests/motion/test_motion_model.py",
                                            "tests/motion/test_motion_model_chain.py"],
    # (the presets' selection without the every-rig bone check, as for whole_body.py: ~5 s in all)
    "src/flexiclip/motion/presets/parts.py": [*_PRESET_TESTS[:-1], _PRESET_TESTS[-1] + " and not every_preset"],
    "src/flexiclip/motion/presets/posing.py": [*_PRESET_TESTS[:-1], _PRESET_TESTS[-1] + " and not every_preset"],
    "src/flexiclip/motion/presets/__init__.py": [*_PRESET_TESTS[:-1], _PRESET_TESTS[-1] + " and not every_preset"],
    # (the layers, items and JSON text, and rlottie against resvg on one scene: ~3 s; the browser tests and
    # test_paint.py's gradient cliparts render the same document much more slowly)
    "src/flexiclip/export/lottie/document.py": ["tests/export/lottie/test_lottie.py",
                                                "tests/export/lottie/test_document.py"],
}

#: Modules whose tests leave threads behind (resvg's, rlottie's): a mutant forked from mutmut's
#: own process, after the clean run, can wait for a lock forever; a fork server avoids that.
FORK_SERVER = {"src/flexiclip/export/lottie/paint.py", "src/flexiclip/export/lottie/clip.py",
               "src/flexiclip/export/lottie/document.py"}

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
    if module in FORK_SERVER:
        toml += 'process_isolation = "forkserver"\n'
    (work / "pyproject.toml").write_text(toml, encoding="utf-8")
    return work


def _verdicts(work: Path, env: dict[str, str]) -> dict[str, str]:
    results = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], cwd=work, env=env,
                             capture_output=True, text=True)
    status: dict[str, str] = {}
    for line in results.stdout.splitlines():
        m = _STATUS.match(line)
        if m:
            status[m["name"]] = m["status"]
    return status


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # the mutated copy, not the checkout
    env.update(OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    return env


def _run_mutmut(work: Path, jobs: int, before: dict[str, str] | None = None, only: list[str] | None = None) -> dict:
    env = _env()
    start = time.monotonic()
    run = subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children", str(jobs), *(only or [])],
                         cwd=work, env=env, capture_output=True, text=True)
    status = _verdicts(work, env)
    killed = sum(s == "killed" for s in status.values())
    survivors = sorted(n for n, s in status.items() if s == "survived")
    scored = killed + len(survivors)
    result = {"mutants": len(status), "killed": killed, "survived": len(survivors),
              "other": {s: sum(v == s for v in status.values())
                        for s in set(status.values()) - {"killed", "survived"}},
              "score": round(killed / scored, 3) if scored else None, "survivors": survivors,
              "seconds": round(time.monotonic() - start, 1), "workdir": str(work),
              "mutmut_exit": run.returncode,
              "mutmut_tail": run.stderr.strip().splitlines()[-3:] if run.returncode else []}
    if before is not None:
        was = sorted(n for n, s in before.items() if s == "survived")
        result["recheck"] = {"survived_before": len(was), "killed_now": [n for n in was if status.get(n) == "killed"]}
    return result


def mutate(module: str, tests: list[str], root: Path, jobs: int, only: list[str] | None = None) -> dict:
    """mutmut's verdict on ``module`` against ``tests``: counts, score and the surviving mutants
    (of the mutants whose names match one of the ``only`` globs, when given)."""
    return _run_mutmut(_scratch_copy(module, tests, root), jobs, only=only)


def recheck(module: str, root: Path, jobs: int) -> dict:
    """An earlier run's scratch copy of ``module`` under ``root`` re-run against the checkout's
    current tests: mutmut re-tests the survivors of functions that new tests reach (and every
    mutant of functions that edited tests reached); the other verdicts stand. The mutated source
    and the test selection are those of the earlier run."""
    work = root / Path(module).stem
    if not (work / "mutants").is_dir():
        raise SystemExit(f"flexiclip: error: no earlier mutation run of {module} in {work}")
    before = _verdicts(work, _env())
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(REPO / "tests", work / "tests", ignore=ignore, dirs_exist_ok=True)  # mutmut copies it on
    return _run_mutmut(work, jobs, before)


_BY_HAND = """
import json, sys
import pytest
from mutmut.mutation.trampoline import set_mutant_under_test
killed = []
for name in sys.argv[1].split(","):
    set_mutant_under_test(name)
    if pytest.main([*sys.argv[2:], "-x", "-qq", "-p", "no:cacheprovider"]) == pytest.ExitCode.TESTS_FAILED:
        killed.append(name)
print("RECHECK " + json.dumps(killed))
"""


def recheck_with(module: str, root: Path, tests: list[str]) -> dict:
    """An earlier run's survivors of ``module`` under ``root`` run against the checkout's ``tests``
    (test files) directly, in one process, each mutant switched on in turn: no mutmut run, so
    no verdict is reset (mutmut would re-test every mutant of a function an edited test file or
    a new test selection reaches). The survivors it kills are listed; the others stand."""
    work = root / Path(module).stem
    env = _env()
    before = _verdicts(work, env)
    survivors = sorted(n for n, s in before.items() if s == "survived")
    for test in tests:
        shutil.copy2(REPO / test, work / "mutants" / test)
    env["PYTHONPATH"] = os.pathsep.join([str(work / "mutants" / "src"), str(work / "mutants")])
    start = time.monotonic()
    run = subprocess.run([sys.executable, "-c", _BY_HAND, ",".join(survivors), *tests], cwd=work / "mutants",
                         env=env, capture_output=True, text=True)
    line = next((ln for ln in run.stdout.splitlines() if ln.startswith("RECHECK ")), "RECHECK null")
    killed = json.loads(line.removeprefix("RECHECK ")) or []
    left = [n for n in survivors if n not in killed]
    scored = sum(s == "killed" for s in before.values()) + len(killed) + len(left)
    return {"mutants": len(before), "survived_before": len(survivors), "killed_now": killed, "survivors": left,
            "score": round((scored - len(left)) / scored, 3) if scored else None,
            "seconds": round(time.monotonic() - start, 1), "workdir": str(work), "exit": run.returncode}


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("modules", nargs="*", help=f"modules to mutate (default all of: {', '.join(TARGETS)})")
    p.add_argument("--workdir", type=Path, default=None, help="where the scratch copies go (default: a temp folder)")
    p.add_argument("--jobs", type=int, default=1, help="mutants tested at once (default 1: a 2-core machine)")
    p.add_argument("--only", action="append", metavar="GLOB",
                   help="only the mutants whose names match (e.g. 'flexiclip.motion.presets.limbs.x_wave_beats*')")
    p.add_argument("--recheck", action="store_true",
                   help="re-run the survivors of an earlier run in --workdir against the current tests")
    p.add_argument("--recheck-with", nargs="+", metavar="TEST_FILE",
                   help="run the survivors of an earlier run in --workdir against these test files, by hand")
    args = p.parse_args(argv)
    modules = args.modules or list(TARGETS)
    unknown = [m for m in modules if m not in TARGETS]
    if unknown:
        p.error(f"no test selection for {unknown}; add them to TARGETS in benchmarks/mutation.py")
    if (args.recheck or args.recheck_with) and args.workdir is None:
        p.error("--recheck and --recheck-with need the --workdir of the earlier run")
    root = args.workdir or Path(tempfile.mkdtemp(prefix="flexiclip-mutation-"))
    if args.recheck_with:
        results = {m: recheck_with(m, root, args.recheck_with) for m in modules}
    else:
        results = {m: recheck(m, root, args.jobs) if args.recheck else mutate(m, TARGETS[m], root, args.jobs, args.only)
                   for m in modules}
    print_json({"machine": machine_info(), "results": results})


if __name__ == "__main__":
    main()
