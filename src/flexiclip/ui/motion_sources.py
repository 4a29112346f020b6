"""Where a run's motion comes from: a built-in motion, key poses, or a text prompt.

Built-in motions are read lazily from :mod:`flexiclip.motion.presets` (issue 9's
interface: ``available_motions()`` and ``build_keyframes(name, rig, *, frames, cycles,
amplitude)``); an installation without it simply offers none.
"""

from __future__ import annotations

import importlib
import inspect
from pathlib import Path

from flexiclip.errors import InputError
from flexiclip.rig.rig import Rig


def _presets():
    try:
        return importlib.import_module("flexiclip.motion.presets")
    except ImportError:
        return None


def builtin_motions() -> dict[str, str]:
    """Name → one-line description of the built-in motions (empty if this version has none)."""
    presets = _presets()
    return dict(presets.available_motions()) if presets is not None else {}


def builtin_keyframes(name: str, rig: Rig, frames: int, cycles: float = 1.0, amplitude: float = 1.0,
                      size: int | None = None) -> dict:
    """The keyframes dictionary of built-in motion ``name`` for ``rig`` (keypoints on a ``size`` canvas;
    passed on where ``build_keyframes`` takes it, to keep the poses inside the canvas).

    Raises
    ------
    InputError
        No built-in motions in this version, or an unknown name / unusable rig.
    """
    presets = _presets()
    if presets is None:
        raise InputError(f"built-in motion {name!r} asked for, but this FlexiClip has no built-in motions; "
                         "use key poses or a text prompt")
    known = presets.available_motions()
    if name not in known:
        raise InputError(f"unknown motion {name!r}; built-in motions: {', '.join(sorted(known)) or 'none'}")
    takes_size = "size" in inspect.signature(presets.build_keyframes).parameters
    extra = {"size": int(size)} if size is not None and takes_size else {}
    return presets.build_keyframes(name, rig, frames=int(frames), cycles=float(cycles), amplitude=float(amplitude),
                                   **extra)


def model_note(model: str) -> str:
    """One line on whether text-prompt runs can work here with ``model``."""
    import torch

    from flexiclip.guidance.sds.loading import TINY_RANDOM

    gpu = "" if torch.cuda.is_available() else " No CUDA GPU here: a real model would take hours on this CPU."
    if not model:
        return "No text-to-video model configured: start the server with --model HUB_ID_OR_FOLDER." + gpu
    if model == TINY_RANDOM:
        return ("Model 'tiny-random' is a tiny random network for tests: its motion is meaningless, "
                "it is not a real model." + gpu)
    if Path(model).is_dir():
        return f"Model folder {model}." + gpu
    try:
        from huggingface_hub import snapshot_download

        snapshot_download(model, local_files_only=True)
    except Exception:  # noqa: BLE001 - any failure means: not in the local cache
        return (f"Model {model!r} is not downloaded here (no weights are fetched at run time); "
                "text prompts will fail until it is." + gpu)
    return f"Model {model} (from the local hub cache)." + gpu
