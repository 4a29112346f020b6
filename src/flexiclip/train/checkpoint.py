"""Atomic checkpoints that load with ``weights_only=True``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from flexiclip.errors import InputError
from flexiclip.io_utils import atomic_write

CHECKPOINT_FORMAT = "flexiclip-checkpoint-v1"


def save_checkpoint(path: Path, state: dict[str, Any]) -> None:
    """Write ``state`` (tensors, numbers, strings, nested dicts/lists) atomically to ``path``."""
    payload = {"format": CHECKPOINT_FORMAT, **state}
    atomic_write(Path(path), lambda p: torch.save(payload, p))


def load_checkpoint(path: Path) -> dict[str, Any]:
    """Read a checkpoint written by :func:`save_checkpoint` (``weights_only=True``: no code runs)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"no checkpoint to resume from: {path} does not exist")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # a truncated or foreign file: unpickling errors vary
        raise InputError(f"cannot read checkpoint {path}: {type(exc).__name__}: {exc}") from None
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise InputError(f"{path} is not a FlexiClip checkpoint")
    return state
