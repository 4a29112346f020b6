"""Where a run computes: the torch device (``auto`` resolved in this one place) and CPU threads."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

from flexiclip.errors import InputError

if TYPE_CHECKING:
    import torch

#: The values of every ``--device`` option.
DEVICES = ("auto", "cpu", "cuda")


def resolve_device(name: str | torch.device) -> torch.device:
    """``auto`` → CUDA when available, else CPU; any other name as it is.

    Parameters
    ----------
    name : str or torch.device
        ``auto``, ``cpu``, ``cuda``, ``cuda:1``, ...

    Returns
    -------
    torch.device

    Raises
    ------
    InputError
        A CUDA device was asked for but none is available.
    """
    import torch

    if isinstance(name, str) and name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    device = torch.device(name)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise InputError("--device cuda was asked for but no CUDA device is available (use --device cpu)")
    return device


def default_threads(cpu_count: int | None) -> int:
    """Threads for CPU runs: one core left free, at most 4.

    torch's default (every core) stalls badly whenever anything else runs: on a
    2-core machine with the other core busy a demo step went from 0.9 s (1 thread)
    to 18 s (2 threads). The small per-frame ops here gain little beyond 4 threads.
    """
    return max(1, min(4, (cpu_count or 2) - 1))


def apply_threads(threads: int) -> None:
    """Set torch's CPU thread count (``0``: :func:`default_threads`)."""
    import torch

    torch.set_num_threads(threads if threads > 0 else default_threads(os.cpu_count()))
