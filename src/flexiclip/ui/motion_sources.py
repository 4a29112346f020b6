"""Where a run's motion comes from: a built-in motion, key poses, or a text prompt
(whose model is :mod:`flexiclip.ui.models`' business).

Built-in motions are read lazily from :mod:`flexiclip.motion.presets` (issue 9's
interface: ``available_motions()`` and ``build_keyframes(name, rig, *, frames, cycles,
amplitude)``); an installation without it simply offers none.
"""

from __future__ import annotations

import importlib
import inspect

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
                      size: int | None = None, part: str | None = None) -> dict:
    """The keyframes dictionary of built-in motion ``name`` for ``rig`` (keypoints on a ``size`` canvas;
    passed on where ``build_keyframes`` takes it, to keep the poses inside the canvas; ``part``: the
body part the motion moves, as ``--part``).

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
    takes = inspect.signature(presets.build_keyframes).parameters
    extra: dict[str, object] = {"size": int(size)} if size is not None and "size" in takes else {}
    if part:
        if "part" not in takes:
            raise InputError("this FlexiClip's built-in motions take no body part")
        extra["part"] = part
    return presets.build_keyframes(name, rig, frames=int(frames), cycles=float(cycles), amplitude=float(amplitude),
                                   **extra)


def gpu_note() -> str:
    """`` No CUDA GPU here ...`` where text prompts would run on the CPU, else ""."""
    import torch

    return "" if torch.cuda.is_available() else " No CUDA GPU here: a real model would take hours on this CPU."
