"""``flexiclip export RUN --spritesheet / --telegram``: game-engine and sticker files from a finished run.

Both read what the run wrote (``frames/frame_*.png``, ``animation.json``), so they need
no re-rendering, and write only inside the run folder.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from flexiclip.errors import InputError
from flexiclip.export.spritesheet import SpriteSheet, write_spritesheet
from flexiclip.export.telegram import TgsReport, write_tgs, write_video_sticker
from flexiclip.io_utils import inside
from flexiclip.runs import layout
from flexiclip.runs.read import frame_paths

__all__ = ["TGS", "VIDEO_STICKER", "run_spritesheet", "run_telegram"]

#: The sticker files in the run folder.
TGS = "animation.tgs"
VIDEO_STICKER = "animation_sticker.webm"


def _rgba_frames(run: Path) -> np.ndarray:
    from PIL import Image

    paths = frame_paths(run)
    if not paths:
        raise InputError(f"{run} has no {layout.FRAMES}/frame_*.png; rebuild them with `flexiclip export {run}`")
    frames = []
    for p in paths:
        with Image.open(p) as im:
            frames.append(np.asarray(im.convert("RGBA")))
    if len({f.shape for f in frames}) > 1:
        raise InputError(f"the frames in {run / layout.FRAMES} differ in size")
    return np.stack(frames)


def _fps(run: Path) -> float:
    """The run's ``fps`` from its ``config.yaml`` (10, the default, when it says none)."""
    import yaml

    try:
        config = yaml.safe_load((run / layout.CONFIG).read_text(encoding="utf-8"))
        fps = float(config.get("fps", 10)) if isinstance(config, dict) else 10.0
    except (OSError, yaml.YAMLError, TypeError, ValueError):
        raise InputError(f"{run / layout.CONFIG} is missing or unreadable; it is not a complete run") from None
    if not fps > 0:
        raise InputError(f"{run / layout.CONFIG}: fps must be positive, got {fps}")
    return fps


def run_spritesheet(run_dir: Path) -> SpriteSheet:
    """``animation_sheet.png`` / ``.json`` / ``.tres`` from the run's PNG frames."""
    run = layout.require_run_dir(run_dir)
    return write_spritesheet(_rgba_frames(run), inside(run, "."), _fps(run))


def run_telegram(run_dir: Path) -> tuple[list[Path], TgsReport | None]:
    """``animation.tgs`` (from ``animation.json``; vector runs only) and ``animation_sticker.webm``.

    Returns
    -------
    paths : list of Path
        The files written.
    report : TgsReport or None
        What fitting the ``.tgs`` into Telegram's limits cost (None: no Lottie in the run).
    """
    run = layout.require_run_dir(run_dir)
    written, report = [], None
    lottie = run / layout.ANIMATION_FILES["lottie"]
    if lottie.is_file():
        try:
            doc = json.loads(lottie.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputError(f"{lottie} is not valid JSON ({exc}); rebuild it with `flexiclip export --lottie`"
                             ) from None
        report = write_tgs(doc, inside(run, TGS))
        written.append(run / TGS)
    written.append(write_video_sticker(_rgba_frames(run), inside(run, VIDEO_STICKER), _fps(run)))
    return written, report
