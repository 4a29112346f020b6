"""Lottie gradients move with their part exactly as the SVG's gradientTransform would (rlottie vs resvg)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flexiclip.svg.paint import Gradient, GradientPaint, GradientStop, ShapePaint
from flexiclip.svg.document import parse_svg_shapes
from flexiclip.svg.resvg_render import render_svg_string
from flexiclip.svg.write import path_data
from flexiclip.export.lottie.document import lottie_animation
from flexiclip.export.lottie.paint import gradient_frames
from flexiclip.export.shape_affine_fit import shape_affine_fit
from flexiclip.export.shape_points import deformed_shape_points
from flexiclip.export.svg.frames import frame_svg_string
from flexiclip.mesh.mesh import Mesh
from flexiclip.mesh.build_mesh import build_mesh

from tests._support.cliparts import PAINT
from tests._support.lottie_tools import assert_pictures_match, off_pixels, rlottie_frames, schema_errors
from tests._support.meshes import canvas_mesh

SIZE = 128
N = 5
#: Most pixels off by more than 10/255 in one 32 px region (:func:`~tests._support.lottie_tools.off_pixels`),
#: a little above what the exact exports give: rlottie's and resvg's anti-aliasing differ along edges.
MOST_OFF = {"gradients": 100, "circle": 40, "clipped": 100, "matte": 100, "octopus_gradient.svg": 250,
            "use_symbol_flowers.svg": 100}


def make_stop(offset: float, color: tuple, opacity: float) -> GradientStop:
    return GradientStop(offset, color, opacity)


def make_gradient(kind: str, stops: tuple, geometry: dict) -> Gradient:
    return Gradient(f"g{kind}", kind, stops, "userSpaceOnUse", np.eye(3), "pad", geometry)


def make_gradient_paint(gradient: Gradient, to_canvas: np.ndarray, opacity: float = 1.0) -> GradientPaint:
    return GradientPaint(gradient, to_canvas, opacity)


def make_shape_paint(fill: GradientPaint | None = None, stroke: GradientPaint | None = None) -> ShapePaint:
    return ShapePaint(fill=fill, stroke=stroke)


STOPS = (make_stop(0.0, (0.95, 0.55, 0.1), 1.0), make_stop(0.45, (0.9, 0.2, 0.5), 0.8),
         make_stop(1.0, (0.2, 0.1, 0.6), 1.0))
SVG = f"""<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {SIZE} {SIZE}">
<rect x="10" y="12" width="60" height="46" fill="#888"/>
<ellipse cx="88" cy="84" rx="30" ry="22" fill="#888"/>
<path d="M14 80 C 30 70 44 110 62 92 L 58 118" fill="none" stroke="#888" stroke-width="7"/>
</svg>"""


def affine(a, b, c, d, e, f) -> np.ndarray:
    return np.array([[a, c, e], [b, d, f], [0.0, 0.0, 1.0]])


def gradient_svg(gid: str, paint: GradientPaint, m: np.ndarray) -> str:
    g = paint.gradient
    stops = "".join(f'<stop offset="{s.offset}" stop-color="rgb({",".join(str(round(255 * c)) for c in s.color)})" '
                    f'stop-opacity="{s.opacity}"/>' for s in g.stops)
    mat = f'matrix({m[0, 0]} {m[1, 0]} {m[0, 1]} {m[1, 1]} {m[0, 2]} {m[1, 2]})'
    geo = " ".join(f'{k}="{v}"' for k, v in g.geometry.items())
    tag = "linearGradient" if g.kind == "linear" else "radialGradient"
    return f'<{tag} id="{gid}" gradientUnits="userSpaceOnUse" gradientTransform="{mat}" {geo}>{stops}</{tag}>'


def gradient_scene() -> tuple[list, Mesh, np.ndarray]:
    """Shapes with a skewed linear fill, an elliptical radial fill and a linear stroke, on a twisting mesh."""
    shapes = parse_svg_shapes(SVG.encode(), SIZE)
    linear = make_gradient("linear", STOPS, {"x1": 0.0, "y1": 0.0, "x2": 1.0, "y2": 0.3})
    shapes[0].paint = make_shape_paint(fill=make_gradient_paint(linear, affine(60, 8, -12, 46, 14, 10), 0.9))
    # an ellipse painted by an elliptical, rotated radial gradient with an offset focus
    radial = make_gradient("radial", STOPS, {"cx": 0.0, "cy": 0.0, "r": 1.0, "fx": 0.35, "fy": -0.2, "fr": 0.0})
    shapes[1].paint = make_shape_paint(fill=make_gradient_paint(radial, affine(26, 9, -6, 17, 86, 82)))
    along = make_gradient("linear", STOPS, {"x1": 14, "y1": 80, "x2": 62, "y2": 118})
    shapes[2].paint = make_shape_paint(stroke=make_gradient_paint(along, np.eye(3)))
    mesh = canvas_mesh(shapes, SIZE, "qa40")
    v = mesh.vertices
    s = np.linspace(0.0, 1.0, N)[:, None, None]
    c = v - SIZE / 2
    twist = np.stack([-c[:, 1], c[:, 0]], -1) * 0.004 * np.linalg.norm(c, axis=-1, keepdims=True)
    stretch = c * np.array([0.12, -0.08])
    vertices = v[None] + np.sin(np.pi * s) * (twist + stretch)[None]
    return shapes, mesh, vertices


@pytest.fixture(scope="module")
def scene():
    return gradient_scene()


def reference_frame(shapes, mesh, vertices_k) -> np.ndarray:
    """resvg's picture of frame k with each gradient moved by its shape's affine fit (as SVG frames do)."""
    pts = deformed_shape_points(shapes, mesh, vertices_k)
    defs, body = [], []
    for i, (shape, p) in enumerate(zip(shapes, pts)):
        a = np.eye(3)
        a[:2] = shape_affine_fit(shape.points, p)
        attrs = dict(shape.attributes)
        for which in ("fill", "stroke"):
            gp = getattr(shape.paint, which)
            if gp is not None:
                defs.append(gradient_svg(f"g{i}{which}", gp, a @ gp.to_canvas))
                attrs[which] = f"url(#g{i}{which})"
                attrs[f"{which}-opacity"] = str(gp.opacity)
        body.append(f'<path d="{path_data(shape.commands, p, 4)}" '
                    + " ".join(f'{k}="{v}"' for k, v in attrs.items()) + "/>")
    svg = (f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {SIZE} {SIZE}"><defs>{"".join(defs)}</defs>'
           + "".join(body) + "</svg>")
    rgba = render_svg_string(svg, SIZE, SIZE)
    return rgba[..., :3] + 1.0 - rgba[..., 3:]


def test_gradients_validate_and_move_like_the_svg(scene) -> None:
    shapes, mesh, vertices = scene
    doc = lottie_animation(shapes, mesh, vertices, SIZE, 10.0)
    assert schema_errors(doc) == []
    kinds = [[it["ty"] for it in layer["shapes"]] for layer in doc["layers"]]
    assert kinds[-1] == ["sh", "gf"]  # linear fill: exact on the canvas
    assert kinds[-2] == ["gr"]  # elliptical radial fill: in its own keyframed frame
    assert "gs" in kinds[0]
    got = rlottie_frames(json.dumps(doc), list(range(N)), SIZE)
    for k in (0, N // 2, N - 1):
        want = reference_frame(shapes, mesh, vertices[k])
        # mean 0.8-0.9 and at most 60 pixels off per region here; not moving the gradients gives a
        # mean of 19, the radial highlight at half its length ~390 pixels off in its region
        assert_pictures_match(got[k], want, mean=1.5, most_off=MOST_OFF["gradients"], what=k)
    assert np.abs(got[0] - got[N // 2]).mean() > 3.0 / 255


CIRCLE = f"""<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {SIZE} {SIZE}">
<circle cx="64" cy="60" r="40" fill="#888"/></svg>"""


def test_a_scaled_circular_radial_gradient_with_an_offset_focus_grows_with_its_shape() -> None:
    """A circle filled by a radial gradient scaled 36x (gradientTransform) with its focus off the centre,
    the circle growing by 30 % and moving: drawn as a plain Lottie radial (no group), like resvg's."""
    shapes = parse_svg_shapes(CIRCLE.encode(), SIZE)
    radial = make_gradient("radial", STOPS, {"cx": 0.0, "cy": 0.0, "r": 1.0, "fx": 0.45, "fy": 0.2, "fr": 0.0})
    shapes[0].paint = make_shape_paint(fill=make_gradient_paint(radial, affine(36, 0, 0, 36, 60, 58)))
    mesh = canvas_mesh(shapes, SIZE, "qa40")
    v = mesh.vertices
    grow = np.linspace(0.0, 1.0, N)[:, None, None] * ((v - np.array([64.0, 60.0])) * 0.3 + np.array([6.0, -4.0]))
    vertices = v[None] + grow
    doc = lottie_animation(shapes, mesh, vertices, SIZE, 10.0)
    assert schema_errors(doc) == []
    items = doc["layers"][0]["shapes"]
    assert [it["ty"] for it in items] == ["sh", "gf"] and items[1]["t"] == 2  # the circular path
    highlight = items[1]["h"]["k"]
    assert highlight == pytest.approx(100 * np.hypot(0.45, 0.2), abs=1e-3)  # |f - c| / r in %, whatever the scale
    got = rlottie_frames(json.dumps(doc), list(range(N)), SIZE)
    for k in (0, N // 2, N - 1):
        # 0.7-1.2 mean and at most 12 pixels off per region here; a radius that ignores the scale
        # gives a mean of 13-22, the highlight at half its length 600-800 pixels off in a region
        assert_pictures_match(got[k], reference_frame(shapes, mesh, vertices[k]), mean=1.5,
                              most_off=MOST_OFF["circle"], what=k)
    assert off_pixels(got[0], got[-1]).sum() > 1000  # it did grow


def test_linear_gradient_parameter_is_exact_under_any_affine() -> None:
    grad = make_gradient_paint(make_gradient("linear", STOPS, {"x1": 2.0, "y1": -1.0, "x2": 5.0, "y2": 3.0}), np.eye(3))
    rng = np.random.default_rng(0)
    maps = np.tile(np.eye(3), (4, 1, 1))
    maps[:, :2] = rng.normal(size=(4, 2, 3)) + np.array([[1, 0, 0], [0, 1, 0]])
    fr = gradient_frames(grad, maps)
    q = rng.normal(size=(50, 2)) * 4
    p1, d = np.array([2.0, -1.0]), np.array([3.0, 4.0])
    t_svg = ((q - p1) @ d) / (d @ d)
    for k in range(4):
        p = q @ maps[k, :2, :2].T + maps[k, :2, 2]  # the same points, moved
        s, e = fr.start[k], fr.end[k]
        t_lottie = ((p - s) @ (e - s)) / ((e - s) @ (e - s))
        np.testing.assert_allclose(t_lottie, t_svg, atol=1e-9)


CLIPPED = """<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">
  <defs><clipPath id="round"><circle cx="50" cy="50" r="34"/><rect x="70" y="70" width="20" height="20"/></clipPath>
  <radialGradient id="sky" cx="40" cy="30" r="60" fx="30" fy="25" gradientUnits="userSpaceOnUse"
     gradientTransform="rotate(20 50 50) scale(1 0.7)"><stop offset="0" stop-color="#fff6c8"/>
     <stop offset="1" stop-color="#2a5de1"/></radialGradient></defs>
  <g clip-path="url(#round)">
    <rect x="0" y="0" width="100" height="55" fill="url(#sky)"/>
    <rect x="0" y="55" width="100" height="45" fill="#1d9b5a"/>
    <path d="M10 60 L30 35 L50 55 L70 30 L95 60 Z" fill="#f2f2f2" stroke="#333" stroke-width="2"/>
  </g>
  <circle cx="50" cy="50" r="34" fill="none" stroke="#333" stroke-width="3"/>
</svg>"""


def test_clip_paths_and_parsed_gradients_follow_the_vector_frames(tmp_path) -> None:
    """A real clipart (clip path on a group, elliptical radial gradient) moved non-rigidly:
    rlottie's frames against resvg's render of the vector frames (which keep clips and gradients)."""
    from flexiclip.clipart.load import load

    path = tmp_path / "badge.svg"
    path.write_text(CLIPPED, encoding="utf-8")
    clip = load(path, size=SIZE)
    mesh = build_mesh(clip)
    v0 = mesh.vertices
    c = v0 - SIZE / 2
    t = np.array([0.0, 0.5, 1.0])[:, None, None]
    twist = np.stack([-c[:, 1], c[:, 0]], -1) * 0.002 * np.linalg.norm(c, axis=-1, keepdims=True)
    vertices = v0[None] + t * (twist + c * np.array([0.06, -0.04]))[None]
    doc = lottie_animation(clip.shapes, mesh, vertices, SIZE, 10.0, source=clip.source)
    assert schema_errors(doc) == []
    masked = [layer for layer in doc["layers"] if layer.get("masksProperties")]
    assert len(masked) == 3 and all(len(layer["masksProperties"]) == 2 for layer in masked)  # circle ∪ square
    got = rlottie_frames(json.dumps(doc), [0, 1, 2], SIZE)
    unclipped = rlottie_frames(json.dumps(lottie_animation(clip.shapes, mesh, vertices, SIZE, 10.0)), [2], SIZE)
    for k in range(3):
        rgba = render_svg_string(frame_svg_string(clip.shapes, mesh, vertices[k], SIZE, source=clip.source),
                                 SIZE, SIZE)
        want = rgba[..., :3] + 1.0 - rgba[..., 3:]
        assert_pictures_match(got[k], want, mean=1.5, most_off=MOST_OFF["clipped"], what=k)
    assert np.abs(unclipped[0] - want).mean() * 255 > 10.0  # without the masks it would be far off


def test_degenerate_gradients_fall_back_to_the_flat_colour(scene) -> None:
    shapes, mesh, vertices = scene
    one_stop = make_gradient("linear", STOPS[:1], {"x1": 0.0, "y1": 0.0, "x2": 1.0, "y2": 0.0})
    no_axis = make_gradient("linear", STOPS, {"x1": 3.0, "y1": 3.0, "x2": 3.0, "y2": 3.0})
    no_radius = make_gradient("radial", STOPS, {"cx": 0.0, "cy": 0.0, "r": 0.0, "fx": 0.0, "fy": 0.0, "fr": 0.0})
    valid = make_gradient("linear", STOPS, {"x1": 0.0, "y1": 0.0, "x2": 1.0, "y2": 0.0})
    collapsing = np.diag([1.0, 0.0, 1.0])  # maps the plane onto a line
    cases = [(one_stop, np.eye(3)), (no_axis, np.eye(3)), (no_radius, np.eye(3)), (valid, collapsing)]
    for gradient, to_canvas in cases:
        copy = [type(s)(s.points, s.commands, dict(s.attributes)) for s in shapes[:1]]
        copy[0].paint = make_shape_paint(fill=make_gradient_paint(gradient, to_canvas))
        doc = lottie_animation(copy + shapes[1:], mesh, vertices, SIZE, 10.0)
        assert schema_errors(doc) == []
        fill = doc["layers"][-1]["shapes"][-1]
        assert fill["ty"] == "fl" and fill["c"]["k"] == [0.5333, 0.5333, 0.5333]  # #888


@pytest.mark.parametrize("name", ["octopus_gradient.svg", "use_symbol_flowers.svg"])
def test_rlottie_matches_the_run_frames_of_a_gradient_clipart(name: str) -> None:
    """Frames as `animate` renders them (mesh renderer, export supersampling) against rlottie, for
    gradient-shaded cliparts bent by a smooth non-rigid motion."""
    import torch

    from flexiclip.clipart.load import load
    from flexiclip.train.config import RunConfig
    from flexiclip.export.background import composite
    from flexiclip.runs.write import render_export_frames

    size = 128
    clip = load(PAINT / name, size=size)
    mesh = build_mesh(clip)
    v0 = mesh.vertices
    base = np.array([size / 2, v0[:, 1].max()])
    height = (base[1] - v0[:, 1]) / size  # 0 at the base, ~1 at the top
    angles = np.radians(8.0) * np.sin(np.linspace(0, np.pi, 6, endpoint=False))[:, None] * height[None]
    rel = v0 - base
    cos, sin = np.cos(angles)[..., None], np.sin(angles)[..., None]
    vertices = base + np.concatenate([cos * rel[:, :1] - sin * rel[:, 1:], sin * rel[:, :1] + cos * rel[:, 1:]], -1)
    cfg = RunConfig(clipart=str(name), size=size)
    rgba = render_export_frames(cfg, clip, mesh, torch.as_tensor(vertices, dtype=torch.float32))
    frames = composite(rgba, (255, 255, 255)) / 255.0  # the RGBA frames on white, as rlottie_frames draws
    doc = lottie_animation(clip.shapes, mesh, vertices, size, 10.0, source=clip.source)
    assert schema_errors(doc) == []
    assert any(it["ty"] in ("gf", "gr") for layer in doc["layers"] for it in layer["shapes"])
    mid = len(vertices) // 2
    got = rlottie_frames(json.dumps(doc), [0, mid], size)
    assert np.abs(vertices[mid] - vertices[0]).max() > 3.0
    for j, k in enumerate((0, mid)):  # frame 0 and mid-clip
        assert_pictures_match(got[j], frames[k], mean=4.0, most_off=MOST_OFF[name], what=(name, k))


def test_luminance_masks_become_luma_track_mattes() -> None:
    """clip_mask_badge: a clip path on a group and a gradient luminance mask on a shape."""
    from flexiclip.clipart.load import load

    clip = load(PAINT / "clip_mask_badge.svg", size=SIZE)
    mesh = build_mesh(clip)
    v0 = mesh.vertices
    c = v0 - SIZE / 2
    vertices = np.stack([v0, v0 + c * np.array([0.06, -0.04]) + np.array([3.0, 2.0])])
    doc = lottie_animation(clip.shapes, mesh, vertices, SIZE, 10.0, source=clip.source)
    assert schema_errors(doc) == []
    layers = doc["layers"]
    mattes = [i for i, layer in enumerate(layers) if layer.get("tt") == 3]
    assert len(mattes) == 1 and layers[mattes[0] - 1].get("td") == 1  # the matte sits just above
    got = rlottie_frames(json.dumps(doc), [0, 1], SIZE)
    for k in (0, 1):
        rgba = render_svg_string(frame_svg_string(clip.shapes, mesh, vertices[k], SIZE, source=clip.source),
                                 SIZE, SIZE)
        # a mean of 5/255 without the matte
        assert_pictures_match(got[k], rgba[..., :3] + 1.0 - rgba[..., 3:], mean=1.5, most_off=MOST_OFF["matte"],
                              what=k)
