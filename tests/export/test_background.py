"""Transparent frames: RGBA PNGs, animated WebP with alpha, a GIF with real transparency, WebM with alpha."""

from __future__ import annotations

import subprocess
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image, ImageSequence

from flexiclip.errors import InputError
from flexiclip.export.background import composite, parse_background
from flexiclip.export.raster import write_gif, write_mp4, write_png_frames
from flexiclip.export.webm import write_webm
from flexiclip.export.webp import write_webp


def _clip(n: int = 5, size: int = 32) -> np.ndarray:
    """A red square sliding right and back, with a half-transparent edge row, on a transparent canvas."""
    f = np.zeros((n, size, size, 4), np.uint8)
    for i in range(n):
        x = 8 + min(i % 10, 10 - i % 10)  # (a clip longer than 10 frames slides back)
        f[i, 8:20, x:x + 12] = [200, 30, 40, 255]
        f[i, 7, x:x + 12] = [200, 30, 40, 140]
    return f


def test_background_specs_parse_and_bad_ones_are_one_line_errors() -> None:
    assert parse_background("transparent").transparent and parse_background(None).colour == (255, 255, 255)
    assert parse_background("transparent:#102030").colour == (16, 32, 48)
    assert parse_background("#FF8000") == parse_background("ff8000") and not parse_background("white").transparent
    with pytest.raises(InputError, match="--background"):
        parse_background("mauve")


@pytest.mark.parametrize("frames", [5, 23])  # 23: past the first key frames' interval (KEY_INTERVAL)
def test_png_frames_and_webp_keep_alpha(tmp_path: Path, frames: int) -> None:
    clip = _clip(frames)
    paths = write_png_frames(clip, tmp_path / "frames")
    with Image.open(paths[2]) as im:
        assert im.mode == "RGBA"
        np.testing.assert_array_equal(np.asarray(im), clip[2])
    write_webp(clip, tmp_path / "a.webp", fps=10)
    with Image.open(tmp_path / "a.webp") as im:
        assert im.n_frames == len(clip) and im.is_animated
        got = [np.asarray(f.convert("RGBA")) for f in ImageSequence.Iterator(im)]
    assert got[0][0, 0, 3] == 0 and got[0][10, 10, 3] == 255  # a transparent corner, an opaque inside
    for frame, want in zip(got, clip):
        np.testing.assert_array_equal(frame, want)  # lossless: each frame is its PNG


def test_gif_transparency_reads_back_with_matted_edges(tmp_path: Path) -> None:
    clip = _clip()
    write_gif(clip, tmp_path / "a.gif", fps=10, background="transparent:#0000ff")
    with Image.open(tmp_path / "a.gif") as im:
        assert im.info.get("transparency") is not None
        got = [np.asarray(f.convert("RGBA")) for f in ImageSequence.Iterator(im)]
    assert len(got) == len(clip)
    for k, (frame, want) in enumerate(zip(got, clip)):
        np.testing.assert_array_equal(frame[..., 3] == 0, want[..., 3] < 128)  # holes exactly where clear
        assert tuple(frame[10, 10 + k, :3]) == (200, 30, 40)
        # the 55 %-covered edge row is the colour matted on the chosen blue, not on black (no dark halo)
        edge = composite(want, (0, 0, 255))[0, 7, 10 + k].astype(int)
        assert np.abs(frame[7, 10 + k, :3].astype(int) - edge).max() <= 8
    write_gif(clip, tmp_path / "w.gif", fps=10, background="white")
    with Image.open(tmp_path / "w.gif") as im:
        assert "transparency" not in im.info
        assert tuple(np.asarray(im.convert("RGB"))[0, 0]) == (255, 255, 255)


def test_mp4_is_composited_on_the_background(tmp_path: Path) -> None:
    import imageio.v3 as iio

    write_mp4(_clip(n=4), tmp_path / "a.mp4", fps=10, background="#000000")
    first = np.asarray(iio.imread(tmp_path / "a.mp4", index=0))
    assert first[0, 0].max() < 20  # black, not white
    write_mp4(_clip(n=4), tmp_path / "b.mp4", fps=10, background="transparent")
    assert np.asarray(iio.imread(tmp_path / "b.mp4", index=0))[0, 0].min() > 235  # white


def test_webm_decodes_with_alpha(tmp_path: Path) -> None:
    clip = _clip(n=6)
    path = write_webm(clip, tmp_path / "a.webm", fps=10)
    exe = imageio_ffmpeg.get_ffmpeg_exe()
    # ffmpeg's native VP9 decoder drops the alpha plane; libvpx-vp9 reads it
    run = subprocess.run([exe, "-v", "error", "-c:v", "libvpx-vp9", "-i", str(path), "-f", "rawvideo",
                          "-pix_fmt", "rgba", "-"], capture_output=True, check=True)
    frames = np.frombuffer(run.stdout, np.uint8).reshape(-1, 32, 32, 4)
    assert len(frames) == len(clip)
    assert frames[0, 0, 0, 3] < 10 and frames[0, 12, 12, 3] > 245  # transparent corner, opaque square
    assert np.abs(frames[..., 3].astype(int) - clip[..., 3]).mean() < 4
    probe = subprocess.run([exe, "-hide_banner", "-c:v", "libvpx-vp9", "-i", str(path)], capture_output=True, text=True)
    assert "yuva420p" in probe.stderr and "Audio" not in probe.stderr


def test_a_run_folder_has_transparent_frames_and_an_animated_webp(pip_run: Path) -> None:
    frames = sorted((pip_run / "frames").glob("frame_*.png"))
    with Image.open(frames[0]) as im:
        assert im.mode == "RGBA"
        rgba = np.asarray(im)
    assert (rgba[[0, 0, -1, -1], [0, -1, 0, -1], 3] == 0).all()  # the corners are transparent
    assert rgba[..., 3].max() == 255  # and the drawing is opaque
    with Image.open(pip_run / "animation.webp") as im:
        assert im.mode == "RGBA" and im.n_frames == len(frames)
    with Image.open(pip_run / "animation.gif") as im:
        assert im.info.get("transparency") is not None  # the default background is transparent


@pytest.mark.parametrize("colour", [(255, 255, 255), (0, 0, 0), (10, 200, 31)])
def test_composite_is_the_float_formula_at_every_alpha_and_value(colour) -> None:
    from flexiclip.export.background import composite

    pairs = np.zeros((2, 256, 256, 4), dtype=np.uint8)  # pixel (alpha, value) of each channel
    pairs[..., 3] = np.arange(256)[:, None]
    pairs[0, ..., :3] = np.arange(256)[None, :, None]
    pairs[1, ..., :3] = np.arange(256)[None, ::-1, None]
    a = pairs[..., 3:].astype(np.float32) / 255.0
    formula = np.rint(pairs[..., :3].astype(np.float32) * a + np.asarray(colour, np.float32) * (1.0 - a))
    assert np.array_equal(composite(pairs, colour), formula.astype(np.uint8))
    rgb = pairs[..., :3]
    assert np.array_equal(composite(rgb, colour), rgb)  # RGB frames come back unchanged
