"""What a benchmark's numbers were measured on: the machine, the libraries and the code."""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import platform
import subprocess
from typing import Any

from benchmarks._lib.paths import REPO


def _git(*cmd: str) -> str | None:
    """``git CMD`` in the repository, or None where git or the repository is missing."""
    try:
        return subprocess.run(["git", *cmd], cwd=REPO, capture_output=True, text=True, timeout=10,
                              check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None


def _version(package: str) -> str | None:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return None


def machine_info(**extra: Any) -> dict[str, Any]:
    """The machine, the library versions and the code measured (commit and changed files in ``src``).

    Call it at the start of a benchmark: the code imported then is the code measured.

    Parameters
    ----------
    **extra
        Entries added as they are (e.g. the ``device`` or ``threads`` a script was given).

    Returns
    -------
    dict
        ``platform``, ``processor``, ``cpu_count``, ``load_average`` (1, 5, 15 min),
        ``python``, ``torch``, ``torch_threads``, ``numpy``, ``scipy``, ``cholespy``,
        ``cuda`` (the GPU's name or None), ``git_commit``, ``src_changes`` (``git status
        --porcelain`` lines of ``src``) and ``src_diff_sha1`` (of ``git diff HEAD -- src``).
    """
    import numpy as np
    import torch

    changed = _git("status", "--porcelain", "--", "src")
    diff = _git("diff", "HEAD", "--", "src")
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "load_average": [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None,
        "python": platform.python_version(),
        "torch": torch.__version__,
        "torch_threads": torch.get_num_threads(),
        "numpy": np.__version__,
        "scipy": _version("scipy"),
        "cholespy": _version("cholespy"),
        "cuda": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
        "git_commit": _git("rev-parse", "--short", "HEAD"),
        "src_changes": changed.splitlines() if changed else [],
        "src_diff_sha1": hashlib.sha1(diff.encode()).hexdigest()[:12] if diff else None,
        **extra,
    }
