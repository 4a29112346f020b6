"""``animation.webp``: the clip as an animated WebP with alpha (Pillow, lossless)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
# WebPImagePlugin registers WEBP: saving one then skips Image.init(), which imports every one of
# Pillow's ~45 format plugins (40-50 ms of each run)
from PIL import Image, WebPImagePlugin  # noqa: F401

from flexiclip.export.background import to_rgba_frames
from flexiclip.export.raster import gif_durations_ms
from flexiclip.io_utils import atomic_write

__all__ = ["write_webp"]


#: libwebp's effort for lossless files (``method``, ``quality``): the lowest pair whose files are as small
#: as the default's. On a 24-frame 256² clip: 0.15 s against 0.83 s at (4, 90), 142.7 kB against 143.9 kB.
LOSSLESS_EFFORT = (1, 50)
#: Frames from one key frame to the next (libwebp's ``kmin``, ``kmax``: ``KEY_INTERVAL - 1``, ``KEY_INTERVAL``).
#: The frames between are stored as their changed rectangles over the frame before, and decode to the
#: same pixels. On Pip's 24-frame 256² clip: 104 ms against 180 ms with every frame a key frame, and
#: 140.5 kB against 142.7 kB (``benchmarks/README.md``, fifteenth round).
KEY_INTERVAL = 10


def write_webp(frames: np.ndarray, path: Path, fps: float, lossless: bool = True, quality: int = 90) -> Path:
    """Write a looping animated WebP that keeps the frames' transparency.

    Parameters
    ----------
    frames : np.ndarray
        ``(N, H, W, 4)`` straight-alpha RGBA (or RGB: opaque) uint8 frames, or floats in [0, 1].
    path : Path
        Output file.
    fps : float
        Frames per second; the delays are those of the GIF (one loop ``N / fps`` s, to 10 ms).
    lossless : bool
        Lossless (default: every decoded frame equals its PNG frame, encoded at
        :data:`LOSSLESS_EFFORT`) or lossy at ``quality``.
    quality : int
        0–100, lossy only.

    Returns
    -------
    Path
        ``path``.
    """
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    f = to_rgba_frames(frames)
    images = [Image.fromarray(fr, mode="RGBA") for fr in f]

    # lossless, libwebp's "quality" is its compression effort
    method, effort = LOSSLESS_EFFORT if lossless else (4, int(quality))

    def write(p: Path) -> None:
        # minimize_size off: the file keeps one entry per frame (a key frame every KEY_INTERVAL)
        images[0].save(p, format="WEBP", save_all=True, append_images=images[1:], loop=0,
                       duration=gif_durations_ms(len(images), fps), lossless=lossless, quality=effort,
                       method=method, exact=True, allow_mixed=False, minimize_size=False, kmin=KEY_INTERVAL - 1,
                       kmax=KEY_INTERVAL)

    return atomic_write(Path(path), write)
