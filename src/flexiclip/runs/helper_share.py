"""The helper process's share of a run folder's writers (:func:`flexiclip.runs.write.write_run_folder`).

Module-level functions of plain arguments (frames, paths, numbers), so that the helper
(:class:`~flexiclip.helper_process.HelperProcess`) can be sent them; no torch.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flexiclip.export.raster import write_gif, write_png_frames
from flexiclip.export.webp import write_webp
from flexiclip.io_utils import inside
from flexiclip.runs.layout import ANIMATION_FILES, FRAMES

#: The animation files :func:`write_frames_gif_webp` writes.
SHARED_KINDS = ("gif", "webp")


def write_frames_gif_webp(frames: np.ndarray, out: Path, fps: float, background: str | None) -> dict[str, Path]:
    """Write ``frames/frame_*.png``, ``animation.gif`` and ``animation.webp`` of the export frames.

    Parameters
    ----------
    frames : np.ndarray
        ``(N, H, W, 4)`` uint8 straight-alpha RGBA export frames.
    out : Path
        The run folder.
    fps : float
        Frames per second.
    background : str or None
        The GIF's background (``--background``; the WebP keeps the transparency).

    Returns
    -------
    dict
        ``"gif"`` and ``"webp"`` → the files written.
    """
    out = Path(out)
    write_png_frames(frames, inside(out, FRAMES))
    return {"gif": write_gif(frames, inside(out, ANIMATION_FILES["gif"]), fps, background),
            "webp": write_webp(frames, inside(out, ANIMATION_FILES["webp"]), fps)}
