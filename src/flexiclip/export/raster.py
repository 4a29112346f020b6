"""Raster outputs: PNG frames, looping GIF, H.264 MP4, high-resolution vector rasterisation."""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

import imageio_ffmpeg
import numpy as np
from PIL import Image

from flexiclip.io_utils import atomic_write
from flexiclip.svg.resvg_render import resvg_png

#: Frames sampled to build the GIF's global palette.
GIF_PALETTE_FRAMES = 12


def to_uint8_frames(frames: np.ndarray) -> np.ndarray:
    """``(N, H, W, 3)`` uint8 from uint8 frames or floats in [0, 1] (clipped, rounded).

    Every writer here takes its ``frames`` in either form: ``(N, H, W, 3)`` (or one
    ``(H, W, 3)`` frame) uint8, or float in [0, 1].
    """
    f = np.asarray(frames)
    if f.ndim == 3:
        f = f[None]
    if f.ndim != 4 or f.shape[-1] != 3 or f.shape[0] == 0:
        raise ValueError(f"frames must be (N, H, W, 3) with N >= 1, got {f.shape}")
    if f.dtype == np.uint8:
        return np.ascontiguousarray(f)
    if not np.issubdtype(f.dtype, np.floating):
        raise ValueError(f"frames must be uint8 or float in [0, 1], got {f.dtype}")
    return (np.clip(np.nan_to_num(f), 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def _video_frames(frames: np.ndarray, fps: float) -> np.ndarray:
    """Checked ``fps`` and ``(N, H, W, 3)`` uint8 frames for an animation file."""
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    return to_uint8_frames(frames)


def _frame_name(i: int, n: int, ext: str) -> str:
    return f"frame_{i:0{max(3, len(str(n - 1)))}d}.{ext}"


def write_png_frames(rgb: np.ndarray, folder: Path) -> list[Path]:
    """Write ``frame_000.png``, … into ``folder``.

    Parameters
    ----------
    rgb : np.ndarray
        The frames (see :func:`to_uint8_frames`).
    folder : Path
        Output folder (created if missing).

    Returns
    -------
    list of Path
        The ``N`` files, in frame order.
    """
    frames = to_uint8_frames(rgb)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, frame in enumerate(frames):
        path = folder / _frame_name(i, len(frames), "png")
        atomic_write(path, lambda p, fr=frame: Image.fromarray(fr).save(p, format="PNG"))
        paths.append(path)
    return paths


def gif_durations_ms(n: int, fps: float) -> list[int]:
    """Per-frame GIF delays (ms, multiples of 10) whose running sum tracks ``k / fps``.

    GIF stores delays in hundredths of a second; rounding the frame *end times*
    instead of each delay keeps one loop exactly ``n / fps`` seconds long (to
    10 ms) instead of drifting (24 fps would otherwise play at 25).
    """
    ends = np.round(np.arange(1, n + 1) * 100.0 / fps).astype(np.int64)
    cs = np.diff(np.concatenate([[0], ends]))
    return [int(max(c, 1)) * 10 for c in cs]


def write_gif(frames: np.ndarray, path: Path, fps: float) -> Path:
    """Write a looping GIF with one global palette (no dithering, no palette flicker).

    Parameters
    ----------
    frames : np.ndarray
        The frames (see :func:`to_uint8_frames`).
    path : Path
        Output file.
    fps : float
        Frames per second.

    Returns
    -------
    Path
        ``path``.
    """
    f = _video_frames(frames, fps)
    pick = np.unique(np.linspace(0, len(f) - 1, min(len(f), GIF_PALETTE_FRAMES)).round().astype(int))
    mosaic = Image.fromarray(np.concatenate(f[pick], axis=0))
    palette = mosaic.quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    images = [Image.fromarray(fr).quantize(palette=palette, dither=Image.Dither.NONE) for fr in f]

    def write(p: Path) -> None:
        images[0].save(
            p, format="GIF", save_all=True, append_images=images[1:], loop=0,
            duration=gif_durations_ms(len(images), fps), disposal=1, optimize=False,
        )

    return atomic_write(Path(path), write)


def write_mp4(frames: np.ndarray, path: Path, fps: float, crf: int = 18) -> Path:
    """Write an H.264 (yuv420p) MP4 playable everywhere.

    Odd widths/heights are padded by one edge-replicated pixel (yuv420p needs
    even sizes); frames are never resized.

    Parameters
    ----------
    frames, path, fps
        As in :func:`write_gif`.
    crf : int
        x264 constant rate factor (0 lossless … 51 worst; 18 ≈ visually lossless).

    Returns
    -------
    Path
        ``path``.
    """
    f = _video_frames(frames, fps)
    _, h, w, _ = f.shape
    if h % 2 or w % 2:
        f = np.pad(f, ((0, 0), (0, h % 2), (0, w % 2), (0, 0)), mode="edge")
    H, W = f.shape[1:3]

    def write(p: Path) -> None:
        writer = imageio_ffmpeg.write_frames(
            str(p), (W, H), fps=fps, codec="libx264", pix_fmt_in="rgb24", pix_fmt_out="yuv420p",
            quality=None, macro_block_size=1, ffmpeg_log_level="error",
            output_params=["-crf", str(int(crf)), "-preset", "medium", "-movflags", "+faststart"],
        )
        writer.send(None)
        for fr in f:
            writer.send(np.ascontiguousarray(fr))
        writer.close()

    return atomic_write(Path(path), write)


def rasterize_svg_frames(svg_paths: Sequence[Path], scale: int = 4) -> np.ndarray:
    """Rasterise vector frames with resvg at ``scale ×`` their size, over white.

    Parameters
    ----------
    svg_paths : sequence of Path
        Frame files (e.g. from :func:`~flexiclip.export.svg.frames.write_svg_frames`),
        all of the same size.
    scale : int
        Zoom factor (default 4: a 256 px canvas gives 1024 px frames).

    Returns
    -------
    np.ndarray
        ``(N, scale * size, scale * size, 3)`` uint8.
    """
    if not svg_paths:
        raise ValueError("no SVG frames given")
    if scale < 1:
        raise ValueError(f"scale must be >= 1, got {scale}")
    out: list[np.ndarray] = []
    for p in svg_paths:
        png = resvg_png(Path(p).read_text(encoding="utf-8"), Path(p).name, zoom=float(scale), background="#ffffff")
        with Image.open(io.BytesIO(png)) as im:
            out.append(np.asarray(im.convert("RGB")))
        if out[-1].shape != out[0].shape:
            raise ValueError(f"{Path(p).name} is {out[-1].shape[:2]} px, the first frame {out[0].shape[:2]} px")
    return np.stack(out)
