"""The Run column's output options: background, fit, sprite sheet and stickers.

They map onto ``flexiclip animate --background / --fit`` and ``flexiclip export
--spritesheet / --telegram`` (:class:`~flexiclip.ui.runs.RunRequest`), through the same
writers. Every run also writes a transparent ``animation.webp``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flexiclip.export.background import DEFAULT_BACKGROUND, parse_background
from flexiclip.ui.runs import RunFiles

__all__ = ["BACKGROUNDS", "RunOutputs", "published_copy"]

#: The background box's suggestions (any ``#RRGGBB`` or ``transparent:#RRGGBB`` is taken too).
BACKGROUNDS = (DEFAULT_BACKGROUND, "white", "black")


@dataclass
class RunOutputs:
    """One run's output options.

    Attributes
    ----------
    background : str
        ``--background`` of the GIF and MP4 (default ``transparent``; WebP and PNG frames stay
        transparent).
    fit : bool
        ``--fit``: crop and scale the canvas to the clip's extent.
    spritesheet : bool
        Also write ``animation_sheet.png`` / ``.json`` / ``.tres``.
    telegram : bool
        Also write ``animation.tgs`` (vector runs) and ``animation_sticker.webm``.
    motion_range : str
        A motion file's ``START:END`` seconds ("" = all of it).
    """

    background: str = DEFAULT_BACKGROUND
    fit: bool = False
    spritesheet: bool = False
    telegram: bool = False
    motion_range: str = ""

    def request_options(self) -> dict[str, Any]:
        """The :class:`~flexiclip.ui.runs.RunRequest` fields; the background is checked here
        (:class:`~flexiclip.errors.InputError` with ``--background``'s message)."""
        background = (self.background or "").strip() or DEFAULT_BACKGROUND
        parse_background(background, "Background")
        return {"background": background, "fit": bool(self.fit), "spritesheet": bool(self.spritesheet),
                "telegram": bool(self.telegram)}


def published_copy(files: RunFiles, shown: dict[Path, Path]) -> RunFiles:
    """``files`` with each path replaced by its published copy in ``shown`` (``folder`` kept)."""
    pick = lambda p: shown[p] if p is not None else None  # noqa: E731
    return dataclasses.replace(
        files, zip=shown[files.zip], gif=shown[files.gif], mp4=pick(files.mp4), svg=pick(files.svg),
        lottie=pick(files.lottie), contact_sheet=pick(files.contact_sheet), checkpoint=pick(files.checkpoint),
        webp=pick(files.webp), sheet=tuple(shown[p] for p in files.sheet),
        stickers=tuple(shown[p] for p in files.stickers))
