"""SVG geometry/paint parsing, textures and the ``load`` entry point."""

from __future__ import annotations

import json
import math
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from flexiclip.svg.shape import SvgShape
from flexiclip.clipart.load import load
from flexiclip.svg.document import parse_svg_shapes
from flexiclip.svg.resvg_render import downsample, render_svg_string, render_texture
from flexiclip.svg.write import shapes_to_svg_string
from flexiclip.rig.rig import Layer, Rig

from tests._support.cliparts import CLIPARTS, SVG_FILES, ClipartCase, is_shaded

NS = 'xmlns="http://www.w3.org/2000/svg"'


def svg(body: str, attrs: str = 'viewBox="0 0 256 256"') -> bytes:
    return f"<svg {NS} {attrs}>{body}</svg>".encode()


def shapes_of(body: str, attrs: str = 'viewBox="0 0 256 256"', size: int = 256) -> list[SvgShape]:
    return parse_svg_shapes(svg(body, attrs), size)


def bezier(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Points of a cubic with control points ``p`` (4, 2) at parameters ``t`` (T,)."""
    t = t[:, None]
    return (1 - t) ** 3 * p[0] + 3 * (1 - t) ** 2 * t * p[1] + 3 * (1 - t) * t**2 * p[2] + t**3 * p[3]


def cubics(shape: SvgShape) -> list[np.ndarray]:
    """Every ``C`` segment of a shape as (4, 2) control points."""
    out, i, cur = [], 0, None
    for c in shape.commands:
        n = {"M": 1, "L": 1, "Q": 2, "C": 3, "Z": 0}[c]
        if c == "C":
            out.append(np.vstack([cur, shape.points[i : i + 3]]))
        if n:
            cur = shape.points[i + n - 1]
        i += n
    return out


# --- coordinates --------------------------------------------------------------------------
def test_viewbox_256_keeps_coordinates_and_absolutises_commands() -> None:
    (s,) = shapes_of('<path d="M10 20 h30 v40 l-5 5 c1 2 3 4 5 6 s 10 0 10 10 q 5 5 10 0 t 10 0 z"/>')
    assert s.commands == "MLLLCCQQZ"
    expected = [(10, 20), (40, 20), (40, 60), (35, 65), (36, 67), (38, 69), (40, 71),
                (42, 73), (50, 71), (50, 81), (55, 86), (60, 81), (65, 76), (70, 81)]  # fmt: skip
    np.testing.assert_allclose(s.points, expected, atol=1e-12)


def test_viewbox_512_scales_by_half() -> None:
    body = '<path d="M100 200 L 300 400 Z"/>'
    (s,) = shapes_of(body, 'viewBox="0 0 512 512" width="512" height="512"')
    np.testing.assert_allclose(s.points, [[50, 100], [150, 200]])


def test_non_square_viewbox_is_centred() -> None:
    (s,) = shapes_of('<path d="M0 0 L200 100"/>', 'viewBox="0 0 200 100"')
    scale = 256 / 200
    np.testing.assert_allclose(s.points, [[0, 64], [256, 64 + 100 * scale]])


def test_without_viewbox_uses_width_height_else_bounds() -> None:
    (s,) = shapes_of('<path d="M128 0 L512 256"/>', 'width="512" height="512"')
    np.testing.assert_allclose(s.points, [[64, 0], [256, 128]])
    (s,) = shapes_of('<path d="M10 10 L110 60"/>', "")  # bounds 100 × 50 → fitted and centred
    np.testing.assert_allclose(s.points, [[0, 64], [256, 192]])


def test_nested_group_transforms() -> None:
    body = (
        '<g transform="translate(100 50)"><g transform="rotate(90)">'
        '<g transform="scale(2 3)"><path d="M1 1 L 2 1"/></g></g></g>'
        '<g transform="matrix(1 0.5 0 1 10 20)"><path d="M4 8"/></g>'
        '<path transform="rotate(180 50 50)" d="M60 50"/>'
    )
    a, b, c = shapes_of(body)
    # (x, y) → scale → (2x, 3y) → rotate 90° → (−3y, 2x) → + (100, 50)
    np.testing.assert_allclose(a.points, [[97, 52], [97, 54]], atol=1e-12)
    np.testing.assert_allclose(b.points, [[14, 30]], atol=1e-12)
    np.testing.assert_allclose(c.points, [[40, 50]], atol=1e-12)


def test_basic_shapes_land_where_expected() -> None:
    body = (
        '<rect x="10" y="20" width="30" height="40"/>'
        '<circle cx="100" cy="100" r="20"/>'
        '<ellipse cx="50" cy="200" rx="30" ry="10"/>'
        '<line x1="1" y1="2" x2="3" y2="4" stroke="black"/>'
        '<polyline points="0,0 10,0 10,10"/>'
        '<polygon points="5 5, 15 5, 15 15"/>'
        '<rect x="0" y="100" width="40" height="20" rx="5"/>'
    )
    rect, circle, ellipse, line, polyline, polygon, rounded = shapes_of(body)
    np.testing.assert_allclose(rect.points, [[10, 20], [40, 20], [40, 60], [10, 60]])
    assert rect.commands == "MLLLZ"
    t = np.linspace(0, 1, 11)
    for cps in cubics(circle):  # cubic quarter circles stay within 0.03 % of the radius
        r = np.linalg.norm(bezier(cps, t) - [100, 100], axis=1)
        np.testing.assert_allclose(r, 20, rtol=3e-4)
    assert len(cubics(circle)) == 4 and circle.commands.endswith("Z")
    for cps in cubics(ellipse):
        q = bezier(cps, t) - [50, 200]
        np.testing.assert_allclose((q[:, 0] / 30) ** 2 + (q[:, 1] / 10) ** 2, 1, rtol=6e-4)
    np.testing.assert_allclose(line.points, [[1, 2], [3, 4]])
    assert (polyline.commands, polygon.commands) == ("MLL", "MLLZ")
    np.testing.assert_allclose(polygon.points, [[5, 5], [15, 5], [15, 15]])
    assert rounded.points[:, 0].min() == 0 and rounded.points[:, 0].max() == 40
    assert not np.any(np.all(rounded.points == [0, 100], axis=1))  # corner cut by rx = ry = 5


def test_arcs_become_cubics_on_the_circle() -> None:
    (s,) = shapes_of('<path d="M 100 100 a 30 30 0 1 0 60 0 A 30 30 0 0 0 100 100 Z"/>')
    assert set(s.commands) == {"M", "C", "Z"}
    t = np.linspace(0, 1, 9)
    for cps in cubics(s):
        r = np.linalg.norm(bezier(cps, t) - [130, 100], axis=1)
        np.testing.assert_allclose(r, 30, rtol=1e-4)
    ys = np.concatenate([bezier(c, t)[:, 1] for c in cubics(s)])
    assert ys.max() > 129 and ys.min() < 71  # both halves of the circle are drawn


def test_subpath_after_close_gets_explicit_move() -> None:
    (s,) = shapes_of('<path d="M10 10 L 20 10 L 20 20 Z L 30 30"/>')
    assert s.commands == "MLLZML"
    np.testing.assert_allclose(s.points[3:], [[10, 10], [30, 30]])


# --- paint --------------------------------------------------------------------------------
def test_stroke_width_scales_with_transform_and_viewbox() -> None:
    body = (
        '<g transform="scale(3)"><path d="M0 0 L 1 1" stroke="red" stroke-width="2"/></g>'
        '<g stroke-width="4"><path transform="scale(4 1)" d="M0 0 L 1 1" stroke="blue"/></g>'
    )
    a, b = shapes_of(body, 'viewBox="0 0 512 512"')
    assert float(a.attributes["stroke-width"]) == pytest.approx(2 * 3 * 0.5)
    assert float(b.attributes["stroke-width"]) == pytest.approx(4 * 2 * 0.5)  # sqrt(det) of scale(4, 1)
    assert (a.attributes["stroke"], b.attributes["stroke"]) == ("#ff0000", "#0000ff")


def test_opacity_colours_and_cascade() -> None:
    body = (
        '<style>.c1 { fill: #0f0 } #big { fill: navy !important }</style>'
        '<g opacity="0.5" fill="red" color="#123456">'
        '<path d="M0 0 L1 1" opacity="0.5" fill-opacity="0.8"/>'
        '<path d="M0 0 L1 1" fill="rgba(0, 0, 255, 0.5)"/>'
        '<path d="M0 0 L1 1" class="c1" style="fill-opacity: 0.25"/>'
        '<path d="M0 0 L1 1" id="big" class="c1" fill="yellow"/>'
        '<path d="M0 0 L1 1" fill="currentColor" stroke="none" fill-rule="evenodd"/>'
        '<path d="M0 0 L1 1" fill="not-a-colour"/>'
        '</g>'
    )
    a, b, c, d, e, f = shapes_of(body)
    assert a.attributes["fill"] == "#ff0000"
    assert float(a.attributes["opacity"]) == pytest.approx(0.25)  # group × element
    assert float(a.attributes["fill-opacity"]) == pytest.approx(0.8)
    assert (b.attributes["fill"], float(b.attributes["fill-opacity"])) == ("#0000ff", pytest.approx(0.5, abs=3e-3))
    assert (c.attributes["fill"], float(c.attributes["fill-opacity"])) == ("#00ff00", 0.25)
    assert d.attributes["fill"] == "#000080"  # id rule beats class rule and attribute
    assert (e.attributes["fill"], e.attributes["fill-rule"]) == ("#123456", "evenodd")
    assert f.attributes["fill"] == "#ff0000"  # invalid value ignored: inherited


def test_gradient_paint_becomes_its_mean_colour() -> None:
    body = (
        '<defs><linearGradient id="g"><stop offset="0" stop-color="#000"/>'
        '<stop offset="1" stop-color="#fff"/></linearGradient></defs>'
        '<rect width="10" height="10" fill="url(#g)"/><rect width="10" height="10" fill="url(#missing) red"/>'
    )
    a, b = shapes_of(body)
    assert a.attributes["fill"] in ("#7f7f7f", "#808080")
    assert b.attributes["fill"] == "#ff0000"


def test_hidden_elements_keep_their_index_and_defs_are_not_drawn() -> None:
    body = (
        '<defs><path id="p" d="M0 0 L 5 5"/></defs>'
        '<path d="M0 0 L1 1"/><g style="display:none"><path d="M0 0 L2 2"/></g>'
        '<path d="M0 0 L3 3" visibility="hidden"/><path d="M0 0 L4 4" fill="none"/>'
        '<use href="#p" x="10" y="20"/>'
    )
    shapes = shapes_of(body)
    assert [s.points[-1, 0] for s in shapes] == [1, 2, 3, 4, 15]
    assert shapes[1].attributes.get("display") == "none" and "display" not in shapes[0].attributes
    assert shapes[2].attributes.get("visibility") == "hidden"
    np.testing.assert_allclose(shapes[4].points, [[10, 20], [15, 25]])
    texture = render_texture(shapes[1:3], 256, 1)
    assert texture[..., 3].max() == 0.0  # hidden shapes draw nothing


def test_symbol_nested_svg_units_and_switch() -> None:
    body = (
        '<symbol id="s" viewBox="0 0 10 10"><rect width="10" height="10"/></symbol>'
        '<use xlink:href="#s" x="20" y="30" width="40" height="40" xmlns:xlink="http://www.w3.org/1999/xlink"/>'
        '<svg x="100" y="100" width="50" height="100" viewBox="0 0 1 1">'
        '<circle cx="0.5" cy="0.5" r="0.5" stroke="red" stroke-width="0.1"/></svg>'
        '<rect x="10%" y="0" width="50%" height="1in"/>'
        '<switch><path d="M 1 1 L 2 2"/><path d="M 3 3 L 4 4"/></switch>'
    )
    sym, circ, rect, sw = shapes_of(body, 'viewBox="0 0 200 200"', size=200)
    np.testing.assert_allclose(sym.points[[0, 2]], [[20, 30], [60, 70]])
    np.testing.assert_allclose([circ.points.min(0), circ.points.max(0)], [[100, 125], [150, 175]])  # meet, centred
    assert float(circ.attributes["stroke-width"]) == pytest.approx(5.0)
    np.testing.assert_allclose(rect.points[[0, 2]], [[20, 0], [120, 96]])
    np.testing.assert_allclose(sw.points, [[1, 1], [2, 2]])  # only the first child of <switch>


def test_round_trip_through_svg_writer() -> None:
    body = (
        '<g transform="translate(3 4) rotate(17)"><path d="M10 10 C 20 0 40 0 50 10 Q 60 30 40 40 Z" '
        'fill="#336699" stroke="#ff8800" stroke-width="3" opacity="0.7"/></g><circle cx="90" cy="80" r="12"/>'
    )
    first = shapes_of(body)
    again = parse_svg_shapes(shapes_to_svg_string(first, 256).encode(), 256)
    assert len(again) == len(first)
    for a, b in zip(first, again):
        assert a.commands == b.commands
        np.testing.assert_allclose(a.points, b.points, atol=5e-4)
        assert a.attributes == b.attributes


# --- textures -----------------------------------------------------------------------------
@pytest.mark.parametrize("svg", [f for f in SVG_FILES if not is_shaded(f)], ids=lambda p: p.name)
def test_flattened_shapes_of_flat_art_render_like_the_original(svg: Path) -> None:
    """The flattened shapes (geometry for binding and export) keep flat paint exactly;
    the texture itself is the source document's render (tests/test_svg_paint.py)."""
    shapes = parse_svg_shapes(svg.read_bytes(), 128, svg.name)
    ours = downsample(render_texture(shapes, 128, 2), 2)
    ref = render_svg_string(svg.read_text(), 128, 128)
    assert ours.shape == ref.shape == (128, 128, 4)
    mae = float(np.abs(ours - ref).mean())
    assert mae < 1.0 / 255.0, (svg.name, mae * 255)
    assert np.all(ours[..., :3] <= ours[..., 3:4] + 1e-6)  # premultiplied


@pytest.mark.parametrize("case", [c for c in CLIPARTS if c.layered], ids=str)
def test_layers_index_every_shape_and_composite_to_the_drawing(case: ClipartCase) -> None:
    clip = load(case.svg, size=128, supersample=1)
    layers = clip.rig.layers
    assert len(layers) >= 2 and clip.textures.shape == (len(layers), 128, 128, 4)
    assert sorted(s for layer in layers for s in layer.shape_ids) == list(range(len(clip.shapes)))
    for layer, texture in zip(layers, clip.textures):  # each layer's texture holds its shapes, in document order
        alone = render_texture([clip.shapes[i] for i in sorted(layer.shape_ids)], 128, 1)
        assert float(np.abs(texture - alone).mean()) < 1.0 / 255, layer.name
    whole = clip.source.render(128, 1)  # the source document, every layer drawn
    np.testing.assert_allclose(clip.texture, whole, atol=2.5 / 255)  # layers composite to the drawing


# --- raster -------------------------------------------------------------------------------
def test_raster_alpha_is_the_silhouette_and_is_centred(tmp_path: Path) -> None:
    from PIL import Image

    from flexiclip.clipart.raster import load_raster

    img = np.zeros((50, 100, 4), np.uint8)
    img[..., 0] = 200
    img[10:40, 20:80, 3] = 255
    Image.fromarray(img, "RGBA").save(tmp_path / "a.png")
    tex = load_raster(tmp_path / "a.png", 64, 2)
    assert tex.shape == (128, 128, 4) and tex.dtype == np.float32
    a = tex[..., 3]
    assert a[:30].max() < 0.02 and a[-30:].max() < 0.02  # letterboxed: 100×50 → 128×64 centred
    assert a[64, 64] == pytest.approx(1.0, abs=1e-3)
    np.testing.assert_allclose(tex[64, 64, :3], [200 / 255, 0, 0], atol=2e-3)
    assert np.all(tex[..., :3] <= tex[..., 3:4] + 1e-6)


def test_raster_white_background_is_keyed_out(tmp_path: Path) -> None:
    from PIL import Image, ImageDraw

    from flexiclip.clipart.raster import load_raster

    big = Image.new("RGB", (480, 480), "white")  # drawn 4× and reduced: anti-aliased edges
    draw = ImageDraw.Draw(big)
    draw.ellipse((80, 80, 400, 400), fill=(30, 90, 200))
    draw.ellipse((200, 200, 280, 280), fill="white")  # enclosed white: must stay opaque
    im = big.resize((120, 120), Image.Resampling.BOX)
    blue = np.array([30, 90, 200]) / 255
    for name in ("b.png", "b.jpg"):
        im.save(tmp_path / name, quality=95)
        tex = load_raster(tmp_path / name, 120, 1)
        a = tex[..., 3]
        assert a[:12, :12].max() < 0.02 and a[-12:, -12:].max() < 0.02
        assert a[35, 60] > 0.97 and a[60, 60] > 0.97
        np.testing.assert_allclose(tex[35, 60, :3], blue, atol=0.04)
        assert np.all(tex[..., :3] <= tex[..., 3:4] + 1e-6)
        if name == "b.png":  # exact edge: keyed alpha follows the true coverage
            true_cov = (np.asarray(big.convert("L")) < 250).reshape(120, 4, 120, 4).mean(axis=(1, 3))
            ring = (true_cov > 0.05) & (true_cov < 0.95) & (np.hypot(*np.mgrid[:120, :120] - 59.5) > 30)
            assert ring.sum() > 50
            np.testing.assert_allclose(a[ring], true_cov[ring], atol=0.08)
            straight = tex[ring][:, :3] / a[ring][:, None]  # un-matted: no white fringe
            np.testing.assert_allclose(straight, np.broadcast_to(blue, straight.shape), atol=0.08)


# --- load ---------------------------------------------------------------------------------
def _rig() -> Rig:
    return Rig(keypoints=np.array([[100.0, 100.0], [150.0, 150.0]]), edges=np.array([[0, 1]]))


def test_load_svg_with_layers_puts_unassigned_shapes_in_the_first_layer(tmp_path: Path) -> None:
    f = tmp_path / "drawing.svg"
    f.write_bytes(svg('<rect x="80" y="80" width="40" height="40" fill="red"/>'
                      '<rect x="140" y="140" width="30" height="30" fill="blue"/>'
                      '<rect x="20" y="20" width="10" height="10" fill="green"/>'))
    rig = _rig()
    rig.layers = [Layer("back", [0], [0]), Layer("front", [1], [1])]
    clip = load(f, size=256, supersample=1, rig=rig)
    assert clip.kind == "svg" and clip.name == "drawing" and clip.textures.shape == (2, 256, 256, 4)
    back, front = clip.textures[..., 3]
    assert back[100, 100] == 1 and back[25, 25] == 1 and back[155, 155] == 0
    assert front[155, 155] == 1 and front[25, 25] == 0
    assert clip.rig.num_keypoints == 2


def test_load_builds_an_automatic_rig_when_none_is_found(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[tuple[tuple[int, ...], int]] = []

    def fake_auto_rig(alpha: np.ndarray, size: int) -> Rig:
        calls.append((alpha.shape, size))
        return Rig(np.array([[10.0, 10.0]]), np.zeros((0, 2), np.int64), source="auto")

    module = types.ModuleType("flexiclip.rig.auto_rig")
    module.auto_rig = fake_auto_rig  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "flexiclip.rig.auto_rig", module)
    f = tmp_path / "lone.svg"
    f.write_bytes(svg('<circle cx="128" cy="128" r="40" fill="#abcdef"/>'))
    clip = load(f, size=64, supersample=2)
    assert calls == [((128, 128), 64)] and clip.rig.source == "auto"
    assert clip.textures.shape == (1, 128, 128, 4)
    assert clip.alpha[64, 64] == 1.0 and clip.alpha[0, 0] == 0.0
    assert clip.shapes[0].points[:, 0].max() == pytest.approx(42.0)  # (128 + 40) / 4


def test_load_raster(tmp_path: Path) -> None:
    from PIL import Image

    img = np.zeros((32, 32, 4), np.uint8)
    img[8:24, 8:24] = (10, 200, 10, 255)
    Image.fromarray(img, "RGBA").save(tmp_path / "sprite.webp", lossless=True)
    clip = load(tmp_path / "sprite.webp", size=64, supersample=1, rig=_rig().__class__(
        np.array([[32.0, 32.0]]), np.zeros((0, 2), np.int64)))
    assert clip.kind == "raster" and clip.shapes == [] and clip.textures.shape == (1, 64, 64, 4)
    assert clip.alpha[32, 32] == pytest.approx(1.0, abs=1e-3) and clip.alpha[2, 2] < 1e-3
    assert math.isclose(float(clip.alpha.sum()), 32 * 32, rel_tol=0.05)


def test_load_with_the_real_automatic_rig(tmp_path: Path) -> None:
    pytest.importorskip("flexiclip.rig.auto_rig")
    f = tmp_path / "blob.svg"
    f.write_bytes(svg('<ellipse cx="128" cy="128" rx="90" ry="40" fill="#884422"/>'))
    clip = load(f, size=64, supersample=2)
    assert clip.rig.source == "auto" and clip.rig.num_keypoints >= 1
    inside = ((clip.rig.keypoints[:, 0] - 32) / 22.5) ** 2 + ((clip.rig.keypoints[:, 1] - 32) / 10) ** 2
    assert np.all(inside <= 1.2)  # keypoints lie on the drawing
