"""document: the layers' fields, order, opacity and skipped shapes, the item order of a shape (paint-order,
the elliptical gradient's groups), masks and mattes wired to their layers, and the compact JSON text."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from flexiclip.export.lottie.document import LOTTIE_PRECISION, lottie_animation, lottie_json, write_lottie
from flexiclip.mesh.mesh import Mesh
from flexiclip.svg.document import parse_svg_shapes

from tests._support.meshes import canvas_mesh

SIZE = 64
HEAD = f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {SIZE} {SIZE}">'


def _scene(body: str, frames: int = 3, shift: tuple[float, float] = (1.25, -0.5)) -> tuple[list, Mesh, np.ndarray]:
    shapes = parse_svg_shapes((HEAD + body + "</svg>").encode(), SIZE)
    mesh = canvas_mesh(shapes, SIZE, "qa30")
    steps = np.arange(frames, dtype=np.float64)[:, None, None]
    return shapes, mesh, mesh.vertices[None] + steps * np.array(shift)


def _vertices(item: dict, frame: int = 0) -> np.ndarray:
    k = item["ks"]["k"]
    return np.asarray(k[frame]["s"][0]["v"] if isinstance(k, list) else k["v"], dtype=np.float64)


SHAPES = """<rect x="4" y="4" width="20" height="20" fill="#ff0000"/>
<rect x="40" y="4" width="20" height="20" fill="#00ff00" display="none"/>
<rect x="4" y="40" width="20" height="20" fill="#0000ff" opacity="0.456789"/>
<rect x="40" y="40" width="0" height="0" fill="#000"/>
<rect x="40" y="40" width="16" height="16" fill="none" stroke="#000" stroke-width="2"/>"""


def test_layers_are_the_drawn_shapes_top_first_with_their_fields() -> None:
    shapes, mesh, vertices = _scene(SHAPES, frames=4)
    doc = lottie_animation(shapes, mesh, vertices, SIZE, 24)
    layers = doc["layers"]
    # hidden (1) and empty (3: a rect of no size has no points) are left out
    assert [layer["nm"] for layer in layers] == ["shape 4", "shape 2", "shape 0"]
    assert [layer["ind"] for layer in layers] == [1, 2, 3]
    for layer in layers:
        assert {k: layer[k] for k in ("ty", "ip", "op", "st", "sr", "ddd")} == {
            "ty": 4, "ip": 0, "op": 4, "st": 0, "sr": 1, "ddd": 0}
        assert "hasMask" not in layer and "tt" not in layer and "td" not in layer
    assert [layer["ks"]["o"]["k"] for layer in layers] == [100.0, 45.679, 100.0]  # opacity in %, 3 decimals
    assert [item["ty"] for item in layers[0]["shapes"]] == ["sh", "st"]
    assert [item["ty"] for item in layers[2]["shapes"]] == ["sh", "fl"]
    assert layers[2]["shapes"][0]["nm"] == "path 0"


def test_the_document_header() -> None:
    shapes, mesh, vertices = _scene(SHAPES, frames=5)
    doc = lottie_animation(shapes, mesh, vertices, np.int64(SIZE), 12)
    head = {k: v for k, v in doc.items() if k != "layers"}
    assert head == {"v": "5.7.0", "ver": 10000, "nm": "flexiclip", "fr": 12.0, "ip": 0, "op": 5, "w": SIZE,
                    "h": SIZE, "ddd": 0, "assets": []}
    assert type(head["fr"]) is float and type(head["w"]) is int and type(head["h"]) is int
    assert lottie_animation(shapes, mesh, vertices, SIZE, 12, name="wave")["nm"] == "wave"
    assert lottie_animation(shapes, mesh, vertices, SIZE, 0.5)["fr"] == 0.5  # a slide show: under 1 fps is fine


def test_a_shape_without_a_subpath_is_skipped_and_the_next_ones_still_written() -> None:
    shapes, mesh, vertices = _scene('<path d="M10 10" stroke="#000" stroke-width="3" stroke-linecap="round"/>'
                                    '<rect x="20" y="20" width="10" height="10" fill="#000"/>')
    assert len(shapes[0].points) == 1  # a lone moveto: one point, no subpath
    assert [layer["nm"] for layer in lottie_animation(shapes, mesh, vertices, SIZE, 10)["layers"]] == ["shape 1"]


@pytest.mark.parametrize("fps", [0.0, -5.0, float("nan")])
def test_a_frame_rate_that_is_not_positive_is_refused(fps: float) -> None:
    shapes, mesh, vertices = _scene(SHAPES)
    with pytest.raises(ValueError) as err:
        lottie_animation(shapes, mesh, vertices, SIZE, fps)
    assert str(err.value) == f"fps must be positive, got {fps}"


def test_precision_rounds_the_path_coordinates() -> None:
    shapes, mesh, vertices = _scene('<path d="M 3.14159 5.27183 L 30.33333 6.66666 L 17.12345 29.98765 Z"/>',
                                    shift=(0.123456, 0.0))
    for precision in (0, 1, 3):
        (layer,) = lottie_animation(shapes, mesh, vertices, SIZE, 10, precision=precision)["layers"]
        v = _vertices(layer["shapes"][0], 1)
        np.testing.assert_array_equal(v, np.round(v, precision))
        if precision == 3:
            assert not np.array_equal(v, np.round(v, 2))
    (layer,) = lottie_animation(shapes, mesh, vertices, SIZE, 10)["layers"]
    v = _vertices(layer["shapes"][0], 1)
    np.testing.assert_array_equal(v, np.round(v, LOTTIE_PRECISION))
    assert LOTTIE_PRECISION == 2 and not np.array_equal(v, np.round(v, 1))


@pytest.mark.parametrize(("order", "items"), [
    ("", ["sh", "st", "fl"]), ("normal", ["sh", "st", "fl"]), ("fill stroke", ["sh", "st", "fl"]),
    ("stroke", ["sh", "fl", "st"]), ("  stroke   fill markers", ["sh", "fl", "st"]),
    ("markers stroke", ["sh", "st", "fl"]),
])
def test_paint_order_puts_the_stroke_below_only_when_it_comes_first(order: str, items: list[str]) -> None:
    attr = f' paint-order="{order}"' if order else ""
    shapes, mesh, vertices = _scene(f'<rect x="8" y="8" width="30" height="20" fill="#123456" stroke="#000"{attr}/>')
    (layer,) = lottie_animation(shapes, mesh, vertices, SIZE, 10)["layers"]
    assert [item["ty"] for item in layer["shapes"]] == items


def test_each_subpath_is_a_named_path_item() -> None:
    shapes, mesh, vertices = _scene('<path d="M4 4 h20 v20 h-20 Z M8 8 h6 v6 h-6 Z M40 40 h10 v10 h-10 Z" '
                                    'fill="#333" fill-rule="evenodd"/>')
    (layer,) = lottie_animation(shapes, mesh, vertices, SIZE, 10)["layers"]
    assert [(item["ty"], item.get("nm")) for item in layer["shapes"]] == [
        ("sh", "path 0"), ("sh", "path 1"), ("sh", "path 2"), ("fl", "fill")]


ELLIPSE = """<defs><radialGradient id="g" cx="0.5" cy="0.5" r="0.5" fx="0.6" fy="0.45">
<stop offset="0" stop-color="#ffffff"/><stop offset="1" stop-color="#0000ff"/></radialGradient></defs>
<rect x="6" y="16" width="50" height="20" fill="url(#g)" {stroke}/>"""


def _group_map(transform: dict, frame: int) -> np.ndarray:
    """The ``(2, 3)`` map ``[U diag(1, ρ) | b]`` a ``gradient frame`` transform stands for."""
    p = np.asarray(transform["p"]["k"][frame]["s"], dtype=np.float64)
    theta = math.radians(transform["r"]["k"][frame]["s"][0])
    ratio = transform["s"]["k"][frame]["s"][1] / 100.0
    u = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    return np.concatenate([u @ np.diag([1.0, ratio]), p[:, None]], axis=1)


@pytest.mark.parametrize("stroke", ["", 'stroke="#000" stroke-width="2"', 'stroke="#000" paint-order="stroke"'])
def test_an_elliptical_radial_fill_lives_in_its_gradient_frame_and_the_stroke_stays_on_the_canvas(
        stroke: str) -> None:
    shapes, mesh, vertices = _scene(ELLIPSE.format(stroke=stroke), frames=3)
    (layer,) = lottie_animation(shapes, mesh, vertices, SIZE, 10, precision=4)["layers"]
    groups = layer["shapes"]
    names = [g["nm"] for g in groups]
    if not stroke:
        assert names == ["gradient fill"]
    else:
        assert names == (["gradient fill", "stroke"] if "paint-order" in stroke else ["stroke", "gradient fill"])
    fill_group = groups[names.index("gradient fill")]
    assert fill_group["ty"] == "gr" and fill_group["np"] == 2
    path, fill, transform = fill_group["it"]
    assert (path["ty"], path["nm"], fill["ty"], transform["ty"], transform["nm"]) == (
        "sh", "path 0", "gf", "tr", "gradient frame")
    assert abs(transform["s"]["k"][0]["s"][1]) == pytest.approx(40.0, abs=0.5)  # 20 px tall, 50 px wide
    corners = np.array([[6.0, 16.0], [56.0, 16.0], [56.0, 36.0], [6.0, 36.0]])
    for k in range(3):
        local = np.asarray(path["ks"]["k"][k]["s"][0]["v"], dtype=np.float64)
        g = _group_map(transform, k)
        canvas = local @ g[:, :2].T + g[:, 2]  # the group's transform takes the paths back to the canvas
        np.testing.assert_allclose(np.sort(canvas, axis=0), np.sort(corners + k * np.array([1.25, -0.5]), axis=0),
                                   atol=0.02)
    if stroke:
        stroke_group = groups[names.index("stroke")]
        assert stroke_group["ty"] == "gr" and stroke_group["np"] == 2
        canvas_path, st, tr = stroke_group["it"]
        assert (canvas_path["nm"], st["ty"], tr["ty"]) == ("path 0", "st", "tr")
        assert tr["p"] == {"a": 0, "k": [0, 0]} and tr["s"] == {"a": 0, "k": [100, 100]}
        np.testing.assert_allclose(np.sort(_vertices(canvas_path, 2), axis=0),
                                   np.sort(corners + 2 * np.array([1.25, -0.5]), axis=0), atol=0.01)


def test_a_circular_or_flat_fill_is_drawn_on_the_canvas() -> None:
    circle = ELLIPSE.format(stroke="").replace('width="50" height="20"', 'width="30" height="30"')
    shapes, mesh, vertices = _scene(circle)
    (layer,) = lottie_animation(shapes, mesh, vertices, SIZE, 10)["layers"]
    assert [item["ty"] for item in layer["shapes"]] == ["sh", "gf"]
    assert layer["shapes"][1]["t"] == 2  # radial
    flat = circle.replace('fill="url(#g)"', 'fill="url(#g)" stroke="url(#g)"')
    shapes, mesh, vertices = _scene(flat)
    (layer,) = lottie_animation(shapes, mesh, vertices, SIZE, 10)["layers"]
    assert [item["ty"] for item in layer["shapes"]] == ["sh", "gs", "gf"]


def test_a_gradient_whose_map_collapses_keeps_the_flat_colour() -> None:
    shapes, mesh, vertices = _scene(ELLIPSE.format(stroke=""))
    squashed = vertices.copy()
    squashed[1, :, 1] = 26.0  # frame 1 flattens the shape onto a line: no affine map to draw the gradient by
    (layer,) = lottie_animation(shapes, mesh, squashed, SIZE, 10)["layers"]
    assert [item["ty"] for item in layer["shapes"]] == ["sh", "fl"]


CLIPPED = """<defs><clipPath id="c"><rect x="10" y="10" width="30" height="30"/></clipPath>
<mask id="m"><rect x="0" y="30" width="64" height="34" fill="#fff"/></mask></defs>
<rect x="0" y="0" width="64" height="64" fill="#e0452b" clip-path="url(#c)"/>
<circle cx="32" cy="32" r="20" fill="#2a7de1" mask="url(#m)"/>
<rect x="50" y="50" width="10" height="10" fill="#000"/>"""


def _clipart(tmp_path: Path, svg: str):
    from flexiclip.clipart.load import load
    from flexiclip.mesh.build_mesh import build_mesh

    (tmp_path / "c.svg").write_text(HEAD + svg + "</svg>", encoding="utf-8")
    clip = load(tmp_path / "c.svg", size=SIZE)
    mesh = build_mesh(clip)
    return clip, mesh, np.stack([mesh.vertices, mesh.vertices + [2.0, 1.0]])


@pytest.mark.parametrize("first", [0, 1, 2])
def test_a_matte_layer_sits_just_above_its_shape_wherever_that_shape_is(first: int, tmp_path: Path) -> None:
    plain = [f'<rect x="{4 + 20 * k}" y="4" width="10" height="10" fill="#000"/>' for k in range(2)]
    masked = '<circle cx="32" cy="40" r="12" fill="#2a7de1" mask="url(#m)"/>'
    body = plain[:first] + [masked] + plain[first:]
    clip, mesh, vertices = _clipart(tmp_path, CLIPPED.split("</defs>")[0] + "</defs>" + "".join(body))
    layers = lottie_animation(clip.shapes, mesh, vertices, SIZE, 10.0, source=clip.source)["layers"]
    names = [layer["nm"] for layer in layers]
    at = names.index(f"shape {first}")
    assert names[at - 1] == f"mask of shape {first}" and layers[at]["tt"] == 3
    assert [k for k, layer in enumerate(layers) if "tt" in layer] == [at]


def test_masks_go_on_their_shape_and_a_matte_layer_sits_just_above_it(tmp_path: Path) -> None:
    clip, mesh, vertices = _clipart(tmp_path, CLIPPED)
    layers = lottie_animation(clip.shapes, mesh, vertices, SIZE, 10.0, source=clip.source)["layers"]
    assert [layer["nm"] for layer in layers] == ["shape 2", "mask of shape 1", "shape 1", "shape 0"]
    assert [layer["ind"] for layer in layers] == [1, 2, 3, 4]
    top, matte, masked_by_matte, clipped = layers
    assert clipped["hasMask"] is True and len(clipped["masksProperties"]) == 1
    assert "hasMask" not in masked_by_matte and "hasMask" not in top and "tt" not in clipped and "tt" not in top
    assert masked_by_matte["tt"] == 3
    assert {k: matte[k] for k in ("ty", "ip", "op", "st", "sr", "ddd", "td")} == {
        "ty": 4, "ip": 0, "op": 2, "st": 0, "sr": 1, "ddd": 0, "td": 1}
    assert matte["ks"]["o"]["k"] == 100.0 and "tt" not in matte
    assert matte["shapes"][0]["nm"] == "mask child"
    without = lottie_animation(clip.shapes, mesh, vertices, SIZE, 10.0)["layers"]
    assert [layer["nm"] for layer in without] == ["shape 2", "shape 1", "shape 0"]
    assert not any("hasMask" in layer or "tt" in layer for layer in without)


def test_a_source_that_does_not_match_the_shapes_is_not_read_for_masks(tmp_path: Path) -> None:
    clip, mesh, vertices = _clipart(tmp_path, CLIPPED)
    shapes = list(clip.shapes)
    keep = [0, 1]  # a source of three elements for two shapes: its indices would point elsewhere
    sub_mesh = canvas_mesh([shapes[k] for k in keep], SIZE, "qa30")
    layers = lottie_animation([shapes[k] for k in keep], sub_mesh, np.stack([sub_mesh.vertices] * 2), SIZE, 10.0,
                              source=clip.source)["layers"]
    assert [layer["nm"] for layer in layers] == ["shape 1", "shape 0"]
    assert not any("hasMask" in layer or "tt" in layer for layer in layers)


def test_lottie_json_is_compact_and_drops_zero_fractions_of_numbers_only() -> None:
    doc = {"a": 12.0, "b": [1.0, -2.0, 2.5, 10.05, 100.0, 0.0], "c": {"d": 3.0}, "e": "x:1.0,y", "f": -0.0,
           "g": [[7.0]], "h": 1.0e21, "i": 10, "j": ['a\\"[2.0]', "[3.0,"], "k\":5.0,": 5.0}
    text = lottie_json(doc)
    assert text == ('{"a":12,"b":[1,-2,2.5,10.05,100,0],"c":{"d":3},"e":"x:1.0,y","f":-0,"g":[[7]],"h":1e+21,'
                    '"i":10,"j":["a\\\\\\"[2.0]","[3.0,"],"k\\":5.0,":5}')
    assert json.loads(text) == doc
    with pytest.raises(ValueError):
        lottie_json({"a": float("nan")})
    with pytest.raises(ValueError):
        lottie_json({"a": [float("inf")]})


def test_write_lottie_writes_the_documents_compact_text_atomically(tmp_path: Path) -> None:
    clip, mesh, vertices = _clipart(tmp_path, CLIPPED)
    target = tmp_path / "out" / "animation.json"
    target.parent.mkdir()
    target.write_text("old", encoding="utf-8")
    got = write_lottie(clip.shapes, mesh, vertices, SIZE, 8.0, str(target), name="n", precision=3,  # type: ignore[arg-type]
                       source=clip.source)
    assert got == target and isinstance(got, Path)
    want = lottie_animation(clip.shapes, mesh, vertices, SIZE, 8.0, name="n", precision=3, source=clip.source)
    assert target.read_text(encoding="utf-8") == lottie_json(want)
    assert sorted(p.name for p in target.parent.iterdir()) == ["animation.json"]  # no temporary file left
    default = write_lottie(clip.shapes, mesh, vertices, SIZE, 8.0, target)
    assert json.loads(default.read_text(encoding="utf-8")) == json.loads(
        lottie_json(lottie_animation(clip.shapes, mesh, vertices, SIZE, 8.0)))
