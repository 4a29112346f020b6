"""Vector and raster exports: exact round trips, valid files, right frame counts and sizes."""

from __future__ import annotations

import re
from pathlib import Path

import defusedxml.ElementTree as DET
import imageio.v3 as iio
import numpy as np
import pytest
from PIL import Image

from flexiclip.svg.shape import COMMAND_POINTS
from flexiclip.svg.document import parse_svg_shapes
from flexiclip.svg.resvg_render import render_svg_string
from flexiclip.errors import MeshError
from flexiclip.export.svg.animated import write_animated_svg
from flexiclip.export.previews import composite_over_white, contact_sheet, rest_picture, trajectory_plot
from flexiclip.export.raster import (
    gif_durations_ms,
    rasterize_svg_frames,
    write_gif,
    write_mp4,
    write_png_frames,
)
from flexiclip.export.shape_points import deformed_shape_points
from flexiclip.export.svg.frames import write_svg_frames
from flexiclip.mesh.mesh import Mesh

from tests._support.meshes import canvas_mesh

SIZE = 64
SVG = f"""<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {SIZE} {SIZE}">
<path d="M10 10 C 20 4 30 16 40 10 L 44 30 Q 30 40 12 30 Z" fill="#d04020" fill-opacity="0.9"/>
<circle cx="30" cy="44" r="9" fill="#2060c0" stroke="#102030" stroke-width="1.5"/>
<path d="M8 54 L 56 50" stroke="#208040" stroke-width="2.5" fill="none"/>
<path d="M50 8 L 58 8 L 58 16 Z" fill="#f0c000"/>
</svg>"""
N = 5
FPS = 10.0


@pytest.fixture(scope="module")
def scene() -> tuple[list, Mesh, np.ndarray]:
    shapes = parse_svg_shapes(SVG.encode(), SIZE)
    mesh = canvas_mesh(shapes, SIZE, "qa20")
    v0 = mesh.vertices
    t = np.linspace(0.0, 1.0, N)[:, None, None]
    c = v0 - SIZE / 2
    swirl = np.stack([-c[:, 1], c[:, 0]], -1) * 0.004 * np.linalg.norm(c, axis=-1, keepdims=True)
    vertices = v0[None] + t * swirl[None] + np.sin(6.28 * t) * np.array([1.7, -0.9])
    return shapes, mesh, vertices


def test_deformed_points_are_affine_equivariant(scene) -> None:
    shapes, mesh, _ = scene
    rest = deformed_shape_points(shapes, mesh, mesh.vertices)
    for s, p in zip(shapes, rest):
        assert p.shape == s.points.shape and np.abs(p - s.points).max() < 1e-9
    A, b = np.array([[0.9, -0.3], [0.25, 1.1]]), np.array([3.0, -2.0])
    moved = deformed_shape_points(shapes, mesh, mesh.vertices @ A.T + b)
    for s, p in zip(shapes, moved):
        assert np.abs(p - (s.points @ A.T + b)).max() < 1e-9


def test_svg_frames_reopen_with_the_deformed_points(scene, tmp_path: Path) -> None:
    shapes, mesh, vertices = scene
    paths = write_svg_frames(shapes, mesh, vertices, SIZE, tmp_path / "frames")
    assert [p.name for p in paths] == [f"frame_{i:03d}.svg" for i in range(N)]
    assert sorted(p.name for p in tmp_path.rglob("*")) == sorted(["frames", *[p.name for p in paths]])
    for i, p in enumerate(paths):
        back = parse_svg_shapes(p.read_bytes(), SIZE)
        expected = deformed_shape_points(shapes, mesh, vertices[i])
        assert len(back) == len(shapes)
        for s, b, e in zip(shapes, back, expected):
            assert b.commands == s.commands
            assert np.abs(b.points - e).max() < 1e-4
            for key in ("fill", "stroke", "stroke-width", "fill-opacity"):
                assert b.attributes.get(key) == s.attributes.get(key)
    assert np.abs(vertices[2] - mesh.vertices).max() > 1.0  # the frames really are deformed


def test_animated_svg_is_valid_and_plays_every_frame(scene, tmp_path: Path) -> None:
    shapes, mesh, vertices = scene
    for mode, count in (("discrete", N), ("linear", N + 1)):
        path = write_animated_svg(shapes, mesh, vertices, SIZE, FPS, tmp_path / f"anim_{mode}.svg", calc_mode=mode)
        root = DET.fromstring(path.read_bytes())
        ns = "{http://www.w3.org/2000/svg}"
        paths = root.findall(f"{ns}path")
        assert len(paths) == len(shapes)
        for k, (el, s) in enumerate(zip(paths, shapes)):
            anim = el.find(f"{ns}animate")
            assert anim is not None
            assert anim.get("attributeName") == "d" and anim.get("repeatCount") == "indefinite"
            assert anim.get("calcMode") == mode
            assert float(anim.get("dur").rstrip("s")) == pytest.approx(N / FPS)
            values = anim.get("values").split(";")
            assert len(values) == count
            if mode == "linear":
                assert values[-1] == values[0]
            for i, d in enumerate(values[:N]):
                letters = re.findall(r"[A-Za-z]", d)
                assert "".join(letters) == s.commands
                nums = np.array(re.findall(r"-?\d+(?:\.\d+)?", d), dtype=float).reshape(-1, 2)
                expected = deformed_shape_points(shapes, mesh, vertices[i])[k]
                assert nums.shape[0] == sum(COMMAND_POINTS[c] for c in s.commands)
                assert np.abs(nums - expected).max() < 1e-3
            assert el.get("d") == values[0]
            assert el.get("fill") == s.attributes.get("fill")


def frames_of(scene) -> np.ndarray:
    shapes, mesh, vertices = scene
    from flexiclip.export.svg.frames import frame_svg_string

    out = []
    for v in vertices:
        rgba = render_svg_string(frame_svg_string(shapes, mesh, v, SIZE), SIZE, SIZE)
        out.append(rgba[..., :3] + 1.0 - rgba[..., 3:])
    return np.stack(out)


def test_png_gif_mp4_reopen_with_all_frames(scene, tmp_path: Path) -> None:
    frames = frames_of(scene)
    u8 = (frames * 255 + 0.5).astype(np.uint8)
    pngs = write_png_frames(frames, tmp_path / "frames")
    assert len(pngs) == N and all(np.array_equal(np.asarray(Image.open(p)), u8[i]) for i, p in enumerate(pngs))

    gif = write_gif(u8, tmp_path / "a.gif", FPS)
    g = iio.imread(gif, index=None)
    assert g.shape[:3] == (N, SIZE, SIZE)
    assert np.abs(g[..., :3].astype(int) - u8).mean() < 2.0
    with Image.open(gif) as im:
        assert im.n_frames == N and im.info.get("loop") == 0
        durations = []
        for i in range(N):
            im.seek(i)
            durations.append(im.info["duration"])
    assert sum(durations) == pytest.approx(1000 * N / FPS, abs=10)

    odd = u8[:, :63, :61]
    mp4 = write_mp4(odd, tmp_path / "a.mp4", FPS)
    m = iio.imread(mp4, plugin="FFMPEG", index=None)
    assert m.shape == (N, 64, 62, 3)  # padded to even sizes, never resized
    assert np.abs(m[:, :63, :61].astype(int) - odd).mean() < 6.0
    meta = iio.immeta(mp4, plugin="FFMPEG")
    assert meta["codec"] == "h264" and meta["pix_fmt"].startswith("yuv420p")
    assert meta["fps"] == pytest.approx(FPS)


def test_gif_durations_track_the_frame_rate() -> None:
    for n, fps in ((24, 24.0), (7, 12.0), (30, 30.0)):
        d = gif_durations_ms(n, fps)
        assert len(d) == n and all(x % 10 == 0 and x > 0 for x in d)
        assert abs(np.cumsum(d) - 1000 * np.arange(1, n + 1) / fps).max() <= 5.0 + 1e-9


def test_rasterize_svg_frames_at_4x(scene, tmp_path: Path) -> None:
    shapes, mesh, vertices = scene
    paths = write_svg_frames(shapes, mesh, vertices[:2], SIZE, tmp_path)
    hq = rasterize_svg_frames(paths, scale=4)
    assert hq.shape == (2, 4 * SIZE, 4 * SIZE, 3) and hq.dtype == np.uint8
    small = hq.reshape(2, SIZE, 4, SIZE, 4, 3).mean(axis=(2, 4)) / 255.0
    assert np.abs(small - frames_of(scene)[:2]).mean() < 2.0 / 255


def test_previews(scene, tmp_path: Path) -> None:
    frames = frames_of(scene)
    sheet = contact_sheet(frames, tmp_path / "sheet.png", columns=3, gap=4)
    img = np.asarray(Image.open(sheet))
    assert img.shape == (2 * SIZE + 3 * 4, 3 * SIZE + 4 * 4, 3)
    tile = img[4 + SIZE + 4 : 4 + 2 * SIZE + 4, 4 + SIZE + 4 : 4 + 2 * SIZE + 4]  # frame 4 (row 1, col 1)
    ref = (frames[4] * 255 + 0.5).astype(np.uint8)
    assert np.array_equal(tile[SIZE // 2 :], ref[SIZE // 2 :])  # label sits at the top-left only

    shapes, mesh, vertices = scene
    targets = np.array([[20.0, 20.0], [40.0, 20.0], [40.0, 44.0], [20.0, 44.0]])
    ids = np.argmin(np.linalg.norm(mesh.vertices[None] - targets[:, None], axis=-1), axis=1)
    kp = vertices[:, ids]
    plot = trajectory_plot(frames[0], kp, tmp_path / "traj.png", edges=[(0, 1), (1, 2), (2, 3)])
    im = np.asarray(Image.open(plot).convert("RGB")).astype(int)
    assert im.shape[0] > 300 and im.shape[1] > 300
    axes = im[:, : int(0.8 * im.shape[1])]  # leave out the colour bar
    # the time colours of the first and the last frame are both drawn on the plot
    for colour in ((68, 1, 84), (253, 231, 37)):
        assert (np.abs(axes - np.array(colour)).sum(-1) < 60).sum() > 5, colour


@pytest.mark.parametrize("side", [64, 60])
def test_rest_picture_is_the_composite_averaged_to_the_size(side: int) -> None:
    rng = np.random.default_rng(side)
    alpha = rng.uniform(size=(side, side, 1)).astype(np.float32)
    texture = np.concatenate([rng.uniform(size=(side, side, 3)).astype(np.float32) * alpha, alpha], axis=2)
    picture = rest_picture(texture, 16)
    assert picture.shape == (16, 16, 3) and picture.dtype == np.uint8
    over_white = composite_over_white(texture) * 255
    if side == 64:  # 4 x the size: each pixel the mean of its 4 x 4 texels, composited
        expected = over_white.reshape(16, 4, 16, 4, 3).mean(axis=(1, 3))
        assert np.abs(picture - expected).max() <= 0.5 + 1e-3
    else:  # another size: resized (Lanczos), so near the block means only on average
        assert abs(picture.mean() - over_white.mean()) < 2.0
    assert rest_picture(np.zeros((64, 64, 4), np.float32), 16).min() == 255  # nothing drawn: white


def test_binding_mismatch_and_bad_vertices_are_reported(scene, tmp_path: Path) -> None:
    shapes, mesh, vertices = scene
    with pytest.raises(MeshError, match="rebuild the mesh"):
        write_svg_frames(shapes[:-1], mesh, vertices, SIZE, tmp_path)
    with pytest.raises(ValueError, match="vertices must be"):
        write_animated_svg(shapes, mesh, vertices[:, :-1], SIZE, FPS, tmp_path / "x.svg")
    assert not list(tmp_path.iterdir())
