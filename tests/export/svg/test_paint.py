"""Vector frames and the animated SVG keep the source paint, and gradients / clips / masks move with their parts."""

from __future__ import annotations

import base64
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from flexiclip.clipart.load import load
from flexiclip.svg.source import to_string
from flexiclip.svg.resvg_render import render_svg_string
from flexiclip.export.svg.animated import animated_svg_string, decompose_affine
from flexiclip.export.svg.frames import frame_svg_string, write_svg_frames
from flexiclip.export.svg.paint import frame_root, plan_paint
from flexiclip.metrics.svg_fidelity import mae_255, svg_fidelity
from flexiclip.mesh.build_mesh import build_mesh

from tests._support.lottie_tools import off_pixels
from tests._support.cliparts import PAINT, repo_svgs, shared_clipart_cases

LIMIT = 1.0
SIZE, SS = 128, 2
#: Most pixels off by more than 10/255 in one 32 px region of a moved frame (resvg against resvg).
MOST_OFF = 8  # 0-1 here


def moved_original(clip, affine: np.ndarray) -> np.ndarray:
    """resvg render of the original document moved rigidly by ``affine`` (canvas px)."""
    doc = to_string(clip.source.canvas_document(SIZE))
    href = "data:image/svg+xml;base64," + base64.b64encode(doc.encode()).decode()
    a = affine
    m = f"matrix({a[0, 0]} {a[1, 0]} {a[0, 1]} {a[1, 1]} {a[0, 2]} {a[1, 2]})"
    svg = (f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {SIZE} {SIZE}" width="{SIZE}" height="{SIZE}">'
           f'<g transform="{m}"><image width="{SIZE}" height="{SIZE}" href="{href}"/></g></svg>')
    return render_svg_string(svg, SIZE * SS, SIZE * SS)


def rotation(deg: float, t: tuple[float, float]) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    r = np.array([[c, -s], [s, c]])
    centre = np.array([SIZE / 2, SIZE / 2])
    out = np.eye(3)
    out[:2, :2] = r
    out[:2, 2] = centre - r @ centre + np.asarray(t)
    return out


@pytest.mark.parametrize("path", repo_svgs() + [c.svg for c in shared_clipart_cases()], ids=lambda p: p.name)
def test_vector_frame0_matches_resvg_of_the_original(path: Path) -> None:
    result = svg_fidelity(path, size=SIZE, supersample=SS, vector=True)
    assert result["vector_frame0"] <= LIMIT, result


@pytest.mark.parametrize("name,affine,user_space", [
    ("clip_mask_badge.svg", rotation(14.0, (5.0, -3.0)), True),
    ("octopus_gradient.svg", rotation(-20.0, (0.0, 4.0)), True),
    ("use_symbol_flowers.svg", rotation(9.0, (-4.0, 2.0)), False),  # box-relative radial gradients of circles
    ("orb_3d.svg", rotation(0.0, (7.0, 5.0)), True),
    ("drop_shadow_fish.svg", rotation(0.0, (-6.0, 3.0)), True),
    ("drop_shadow_fish.svg", rotation(28.0, (-4.0, 2.0)), True),  # the shadow's offset turns with the fish
    ("sticker_with_image.svg", rotation(6.0, (5.0, 3.0)), True),  # the embedded image moves too
    ("figma_blob_filters.svg", rotation(0.0, (9.0, -7.0)), True),  # filter regions in user units
    ("inkscape_noto_style.svg", rotation(-8.0, (3.0, -9.0)), True),  # flipped gradients, a nested <svg>
])
def test_paint_moves_with_its_part(name: str, affine: np.ndarray, user_space: bool) -> None:
    """A rigid motion of the mesh moves every path, gradient, clip path and mask exactly as the original moved."""
    clip = load(PAINT / name, size=SIZE, supersample=SS)
    mesh = build_mesh(clip)
    v = mesh.vertices @ affine[:2, :2].T + affine[:2, 2]
    ref = moved_original(clip, affine)
    ours = render_svg_string(frame_svg_string(clip.shapes, mesh, v, SIZE, source=clip.source), SIZE * SS, SIZE * SS)
    err = mae_255(ours, ref)
    assert err <= 0.5, f"{name}: moved frame {err:.3f}/255"
    # and no local error the mean would hide (pixels off by more than 10/255 in any 32 px region)
    assert off_pixels(ours, ref).max() <= MOST_OFF, (name, off_pixels(ours, ref).tolist())
    # with the paint left where it was (paths moved alone) the frame is visibly off
    offsets = np.concatenate([[0], np.cumsum([len(s.points) for s in clip.shapes])])
    pts = mesh.bound_points(v[None])
    plan = plan_paint(clip.source, clip.shapes, [pts[:, offsets[k]:offsets[k + 1]] for k in range(len(clip.shapes))])
    if user_space:
        plan.moved = []
        stuck = to_string(clip.source.canvas_document(SIZE, frame_root(clip.source, plan, 0)[0]))
        assert mae_255(render_svg_string(stuck, SIZE * SS, SIZE * SS), ref) > 2 * err + 0.3


SHADOW = ('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 128 128"><defs>'
          '<filter id="sh" x="-50%" y="-50%" width="200%" height="200%"><feOffset in="SourceAlpha" dx="14" dy="0"/>'
          '<feGaussianBlur stdDeviation="1.5"/><feComponentTransfer><feFuncA type="linear" slope="0.6"/>'
          '</feComponentTransfer><feMerge><feMergeNode/><feMergeNode in="SourceGraphic"/></feMerge></filter></defs>'
          '<g filter="url(#sh)"><rect x="34" y="44" width="40" height="40" fill="#e33"/>'
          '<circle cx="54" cy="64" r="10" fill="#fd0"/></g>'
          '<rect x="96" y="10" width="20" height="20" fill="#36c" style="filter: drop-shadow(0 8px 0 #000)"/></svg>')


@pytest.mark.parametrize("affine", [rotation(90.0, (0.0, 0.0)), rotation(-35.0, (6.0, -4.0)),
                                    rotation(0.0, (-10.0, 7.0))], ids=["quarter-turn", "turn-and-move", "move"])
def test_a_drop_shadow_moves_and_turns_with_its_shape(tmp_path: Path, affine: np.ndarray) -> None:
    """feOffset (and a drop-shadow() filter function) in user space: the shadow follows the shape's motion."""
    path = tmp_path / "shadow.svg"
    path.write_text(SHADOW)
    clip = load(path, size=SIZE, supersample=SS)
    mesh = build_mesh(clip)
    v = mesh.vertices @ affine[:2, :2].T + affine[:2, 2]
    ref = moved_original(clip, affine)
    frame = frame_svg_string(clip.shapes, mesh, v, SIZE, source=clip.source)
    ours = render_svg_string(frame, SIZE * SS, SIZE * SS)
    assert mae_255(ours, ref) <= 0.5
    if affine[0, 1] != 0.0:  # turned: where the shadow now lies (under the square, 14 px "east" turned)
        east = affine[:2, :2] @ np.array([14.0, 0.0])
        x, y = affine[:2, :2] @ np.array([54.0 - 20.0 + 2.0, 64.0]) + affine[:2, 2] + east
        assert ours[int(y * SS), int(x * SS), 3] > 0.4  # the turned shadow is there


def test_rest_frames_are_the_original_document(tmp_path: Path) -> None:
    clip = load(PAINT / "orb_3d.svg", size=64, supersample=1)
    mesh = build_mesh(clip)
    paths = write_svg_frames(clip.shapes, mesh, mesh.vertices[None].repeat(2, 0), 64, tmp_path, source=clip.source)
    text = paths[0].read_text()
    assert "radialGradient" in text and 'filter="url(#shadow)"' in text and "-f0" not in text  # nothing copied


def test_animated_svg_moves_gradients_and_shows_frame_0() -> None:
    clip = load(PAINT / "octopus_gradient.svg", size=SIZE, supersample=1)
    mesh = build_mesh(clip)
    frames = np.stack([mesh.vertices @ rotation(a, (0, 0))[:2, :2].T + rotation(a, (0, 0))[:2, 2]
                       for a in (0.0, 8.0, 16.0)])
    text = animated_svg_string(clip.shapes, mesh, frames, SIZE, 12.0, source=clip.source)
    root = ET.fromstring(text)
    anims = [el for el in root.iter() if str(el.tag).endswith("animateTransform")]
    assert anims and {a.get("attributeName") for a in anims} == {"gradientTransform"}
    assert {a.get("type") for a in anims} == {"translate", "rotate", "skewX", "scale"}
    rot = next(a for a in anims if a.get("type") == "rotate")
    angles = np.array([float(x) for x in rot.get("values").split(";")])
    np.testing.assert_allclose(angles - angles[0], [0.0, 8.0, 16.0], atol=1e-3)  # on top of its own transform
    still = render_svg_string(text, SIZE, SIZE)  # resvg shows the base values: frame 0
    frame0 = render_svg_string(frame_svg_string(clip.shapes, mesh, frames[0], SIZE, source=clip.source), SIZE, SIZE)
    assert mae_255(still, frame0) < 0.05
    assert sum(1 for el in root.iter() if str(el.tag).endswith("}animate")) == len(clip.shapes)


def test_animated_svg_turns_the_filtered_group(tmp_path: Path) -> None:
    path = tmp_path / "shadow.svg"
    path.write_text(SHADOW)
    clip = load(path, size=SIZE, supersample=SS)
    mesh = build_mesh(clip)
    frames = np.stack([mesh.vertices @ rotation(a, (0.0, 0.0))[:2, :2].T + rotation(a, (0.0, 0.0))[:2, 2]
                       for a in (0.0, 20.0, 40.0)])
    root = ET.fromstring(animated_svg_string(clip.shapes, mesh, frames, SIZE, 12.0, source=clip.source))
    group = next(el for el in root.iter() if el.get("filter") == "url(#sh)")
    rot = next(a for a in group if a.get("type") == "rotate" and a.get("attributeName") == "transform")
    angles = np.array([float(x) for x in rot.get("values").split(";")])
    np.testing.assert_allclose(angles - angles[0], [0.0, 20.0, 40.0], atol=1e-3)
    for k in (1, 2):  # the group's transform at frame k, with the paths' d of frame k, is frame k's picture
        frame = ET.fromstring(frame_svg_string(clip.shapes, mesh, frames[k], SIZE, source=clip.source))
        twin = next(el for el in frame.iter() if el.get("filter") == "url(#sh)")
        m = rotation(20.0 * k, (0.0, 0.0))
        assert twin.get("transform", "").startswith("matrix(")
        vals = [float(x) for x in twin.get("transform")[7:-1].split()]
        np.testing.assert_allclose(vals[:4], [m[0, 0], m[1, 0], m[0, 1], m[1, 1]], atol=1e-6)


def test_decompose_affine_composes_back() -> None:
    rng = np.random.default_rng(0)
    m = np.tile(np.eye(3), (50, 1, 1))
    m[:, :2] = rng.normal(size=(50, 2, 3)) * 3
    m[0, :2, :2] = [[1, 0], [0, -1]]  # a reflection
    t, theta, phi, s = decompose_affine(m)
    for i in range(len(m)):
        th, ph = math.radians(theta[i]), math.radians(phi[i])
        r = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
        k = np.array([[1.0, math.tan(ph)], [0.0, 1.0]])
        np.testing.assert_allclose(r @ k @ np.diag(s[i]), m[i, :2, :2], atol=1e-9)
        np.testing.assert_allclose(t[i], m[i, :2, 2])
