"""``--compare REF``: time a git ref's library code beside the working tree's.

The ref's files come from ``git archive REF`` unpacked into a temporary folder; only
its ``src`` is used, so the *measuring* code is always the tree's (the benchmark
script itself), run in subprocesses whose ``flexiclip`` is imported from either
``src``. Both ``src`` folders are byte-compiled first, as an installed package is (an
editable install, or ``PYTHONDONTWRITEBYTECODE``, would otherwise recompile every module
in every run). The runs alternate (ref, tree, ref, tree, ...) so that a change of the
machine's load hits both. The worker subprocesses also import ``benchmarks`` (this
checkout), so a benchmark can be its own worker: ``python -m benchmarks.speed.NAME
--worker ...``; such a worker must import from ``flexiclip`` only names that the
refs it is compared with have too (the ref may be older than the tree's layout).
"""

from __future__ import annotations

import compileall
import os
import statistics
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path

from benchmarks._lib.paths import REPO
TREE_SRC = REPO / "src"


def extract_ref(ref: str, into: Path) -> Path:
    """``git archive REF`` of this repository unpacked into ``into``; returns its ``src``."""
    archive = subprocess.run(["git", "-C", str(REPO), "archive", ref], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into / "src"


def byte_compile(src: Path) -> None:
    """Write the ``__pycache__`` of every module under ``src`` (as ``pip install`` does)."""
    compileall.compile_dir(str(src), quiet=2)


def library_env(src: Path) -> dict[str, str]:
    """Environment of a subprocess that imports ``flexiclip`` from ``src`` and ``benchmarks`` from this checkout."""
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(src), str(REPO)]))


def alternate(ref: str, repeats: int, measure: Callable[[Path, Path], float]) -> dict[str, list[float]]:
    """``measure(src, out)`` with the ref's and the tree's ``src``, alternating, ``repeats`` times each.

    Parameters
    ----------
    ref : str
        A git ref of this repository (e.g. ``35ec7d2``).
    repeats : int
        Pairs of runs (ref, then tree).
    measure : callable
        ``(src, out) -> seconds``: one measurement with ``flexiclip`` from ``src``; ``out`` is a
        fresh path (not created) inside a temporary folder, for a run's outputs.

    Returns
    -------
    dict
        ``{"ref": [seconds, ...], "tree": [seconds, ...]}`` in run order.
    """
    runs: dict[str, list[float]] = {"ref": [], "tree": []}
    with tempfile.TemporaryDirectory() as tmp:
        ref_src = extract_ref(ref, Path(tmp))
        for src in (ref_src, TREE_SRC):
            byte_compile(src)
        for i in range(repeats):
            for key, src in (("ref", ref_src), ("tree", TREE_SRC)):
                runs[key].append(measure(src, Path(tmp) / f"{key}_{i}"))
    return runs


def medians(runs: dict[str, list[float]]) -> tuple[float, float]:
    """Medians of the ref's and of the tree's runs."""
    return statistics.median(runs["ref"]), statistics.median(runs["tree"])
