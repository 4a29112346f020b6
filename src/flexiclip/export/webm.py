"""WebM (VP9) video with alpha, through the ffmpeg of ``imageio-ffmpeg`` (``libvpx-vp9``, ``yuva420p``)."""

from __future__ import annotations

from pathlib import Path

import imageio_ffmpeg
import numpy as np

from flexiclip.export.background import to_rgba_frames
from flexiclip.io_utils import atomic_write

__all__ = ["write_webm"]


def write_webm(frames: np.ndarray, path: Path, fps: float, crf: int = 30, bitrate: str | None = None) -> Path:
    """Write a VP9 WebM whose transparent pixels stay transparent (no audio track).

    Odd sizes are padded by one transparent pixel (4:2:0 needs even sides).

    Parameters
    ----------
    frames : np.ndarray
        ``(N, H, W, 4)`` straight-alpha RGBA (or RGB) uint8 frames, or floats in [0, 1].
    path : Path
        Output file.
    fps : float
        Frames per second.
    crf : int
        VP9 constant quality (0 best … 63 worst; default 30).
    bitrate : str or None
        A bitrate cap such as ``"400k"`` (constrained quality); None: quality only.

    Returns
    -------
    Path
        ``path``.
    """
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    f = to_rgba_frames(frames)
    _, h, w, _ = f.shape
    if h % 2 or w % 2:
        f = np.pad(f, ((0, 0), (0, h % 2), (0, w % 2), (0, 0)))
    H, W = f.shape[1:3]
    params = ["-crf", str(int(crf)), "-b:v", bitrate or "0", "-an", "-auto-alt-ref", "0", "-row-mt", "1",
              "-deadline", "good", "-cpu-used", "4", "-f", "webm"]

    def write(p: Path) -> None:
        writer = imageio_ffmpeg.write_frames(
            str(p), (W, H), fps=fps, codec="libvpx-vp9", pix_fmt_in="rgba", pix_fmt_out="yuva420p",
            quality=None, macro_block_size=1, ffmpeg_log_level="error", output_params=params,
        )
        writer.send(None)
        for fr in f:
            writer.send(np.ascontiguousarray(fr))
        writer.close()

    return atomic_write(Path(path), write)
