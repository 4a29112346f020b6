"""Raster outputs: PNG frames, looping GIF, H.264 MP4, high-resolution vector rasterisation.

Frames come in as RGB or straight-alpha RGBA (:mod:`flexiclip.export.background`):
PNG frames keep their alpha, the GIF and the MP4 take a ``--background``.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from functools import partial
from pathlib import Path

import imageio_ffmpeg
import numpy as np
from PIL import Image

from flexiclip.export.background import Background, composite, parse_background, to_rgba_frames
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
    """Checked ``fps`` and ``(N, H, W, 4)`` uint8 RGBA frames for an animation file."""
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    return to_rgba_frames(frames)


#: zlib level of the PNG files a run writes (frames, previews). Pillow's default, 6, took 0.124 s
#: for 24 frames of 256² against 0.055 s at 1, for files 9 % larger (370 against 405 kB).
PNG_COMPRESS_LEVEL = 1

#: Alpha (0–255) below which a GIF pixel is transparent.
GIF_ALPHA_CUTOFF = 128


def _frame_name(i: int, n: int, ext: str) -> str:
    return f"frame_{i:0{max(3, len(str(n - 1)))}d}.{ext}"


def write_png_frames(rgb: np.ndarray, folder: Path) -> list[Path]:
    """Write ``frame_000.png``, … into ``folder`` (RGBA when the frames have alpha).

    Parameters
    ----------
    rgb : np.ndarray
        The frames: ``(N, H, W, 4)`` straight-alpha RGBA, or RGB (see :func:`to_uint8_frames`).
    folder : Path
        Output folder (created if missing).

    Returns
    -------
    list of Path
        The ``N`` files, in frame order.
    """
    frames = to_rgba_frames(rgb) if np.asarray(rgb).shape[-1] == 4 else to_uint8_frames(rgb)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, frame in enumerate(frames):
        path = folder / _frame_name(i, len(frames), "png")
        atomic_write(path, partial(Image.fromarray(frame).save, format="PNG", compress_level=PNG_COMPRESS_LEVEL))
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


def write_gif(frames: np.ndarray, path: Path, fps: float, background: Background | str | None = None) -> Path:
    """Write a looping GIF with one global palette (no dithering, no palette flicker).

    Parameters
    ----------
    frames : np.ndarray
        RGBA or RGB frames (see :func:`~flexiclip.export.background.to_rgba_frames`).
    path : Path
        Output file.
    fps : float
        Frames per second.
    background : Background or str or None
        ``--background`` (:func:`~flexiclip.export.background.parse_background`; None:
        transparent). Transparent: pixels of alpha below :data:`GIF_ALPHA_CUTOFF` take
        the palette's last entry, the GIF's transparent colour, and the others are
        matted against the background colour (no dark halo); every frame replaces the
        one before (disposal 2). Opaque: the frames are composited over the colour.

    Returns
    -------
    Path
        ``path``.
    """
    bg = background if isinstance(background, Background) else parse_background(background)
    rgba = _video_frames(frames, fps)
    f = composite(rgba, bg.colour)
    hole = rgba[..., 3] < GIF_ALPHA_CUTOFF if bg.transparent else np.zeros(f.shape[:3], dtype=bool)
    colours = 255 if hole.any() else 256
    pick = np.unique(np.linspace(0, len(f) - 1, min(len(f), GIF_PALETTE_FRAMES)).round().astype(int))
    shown = [fr[~h] for fr, h in zip(f[pick], hole[pick])]
    pixels = np.concatenate(shown, axis=0) if sum(len(s) for s in shown) else f[pick].reshape(-1, 3)
    mosaic = Image.fromarray(pixels[None, :, :])
    found = mosaic.quantize(colors=colours, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    entries = (found.getpalette() or [0, 0, 0])[: 3 * colours]
    used = len(entries) // 3
    palette = Image.new("P", (1, 1))
    palette.putpalette(entries + entries[:3] * (256 - used))  # unused entries repeat entry 0
    full = entries + list(bg.colour) * (256 - used)  # ... and the transparent one, 255, is the matte colour
    images = []
    for fr, h in zip(f, hole):
        index = np.asarray(Image.fromarray(fr).quantize(palette=palette, dither=Image.Dither.NONE)).copy()
        index[index >= used] = 0
        index[h] = 255
        image = Image.fromarray(index, mode="P")
        image.putpalette(full)
        images.append(image)
    extra = {"transparency": 255, "disposal": 2} if colours == 255 else {"disposal": 1}

    def write(p: Path) -> None:
        images[0].save(
            p, format="GIF", save_all=True, append_images=images[1:], loop=0,
            duration=gif_durations_ms(len(images), fps), optimize=False, **extra,
        )

    return atomic_write(Path(path), write)


def write_mp4(frames: np.ndarray, path: Path, fps: float, crf: int = 18,
              background: Background | str | None = None) -> Path:
    """Write an H.264 (yuv420p) MP4 playable everywhere.

    Odd widths/heights are padded by one edge-replicated pixel (yuv420p needs
    even sizes); frames are never resized.

    Parameters
    ----------
    frames, path, fps
        As in :func:`write_gif`.
    crf : int
        x264 constant rate factor (0 lossless … 51 worst; 18 ≈ visually lossless).
    background : Background or str or None
        The colour RGBA frames are composited over (transparent, the default, means white).

    Returns
    -------
    Path
        ``path``.
    """
    bg = background if isinstance(background, Background) else parse_background(background)
    f = composite(_video_frames(frames, fps), bg.colour)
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
