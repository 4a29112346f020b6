"""Lottie export: valid against the specification's schema, faithful to the vector frames under rlottie."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from flexiclip.svg.document import parse_svg_shapes
from flexiclip.svg.resvg_render import render_svg_string
from flexiclip.export.lottie.document import lottie_animation, write_lottie
from flexiclip.export.shape_points import deformed_shape_points
from flexiclip.export.svg.frames import frame_svg_string
from flexiclip.mesh.mesh import Mesh

from tests._support.lottie_tools import assert_pictures_match, rlottie_frames, schema_errors
from tests._support.meshes import canvas_mesh

SIZE = 96
N = 6
FPS = 12.0
# Lines, quadratics, cubics, an arc, an even-odd hole, round caps and joins, a dashed
# stroke, paint-order, group opacity, fill/stroke opacity and a hidden shape.
SVG = f"""<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {SIZE} {SIZE}">
<path d="M10 10 C 25 2 40 20 55 10 L 60 40 Q 35 55 12 40 Z" fill="#d04020" fill-opacity="0.9"/>
<path d="M20 50 h 40 v 35 h -40 Z M 30 60 h 20 v 15 h -20 Z" fill="#2060c0" fill-rule="evenodd"
      stroke="#102030" stroke-width="2" stroke-linejoin="round"/>
<g opacity="0.7"><circle cx="75" cy="30" r="12" fill="#f0c000" stroke="#806000" stroke-width="4"
      paint-order="stroke"/></g>
<path d="M8 90 L 50 88 L 88 92" stroke="#208040" stroke-width="3" stroke-linecap="round" fill="none"/>
<path d="M70 55 A 12 8 20 1 1 86 75" stroke="#802080" stroke-width="2.5" stroke-dasharray="5 3" fill="none"/>
<rect x="0" y="0" width="10" height="10" fill="#000" display="none"/>
</svg>"""


@pytest.fixture(scope="module")
def scene() -> tuple[list, Mesh, np.ndarray]:
    shapes = parse_svg_shapes(SVG.encode(), SIZE)
    mesh = canvas_mesh(shapes, SIZE, "qa30")
    v = mesh.vertices
    s = np.linspace(0.0, 1.0, N)[:, None, None]
    c = v - SIZE / 2
    swirl = np.stack([-c[:, 1], c[:, 0]], -1) * 0.003 * np.linalg.norm(c, axis=-1, keepdims=True)
    vertices = v[None] + np.sin(np.pi * s) * swirl[None] + np.sin(2 * np.pi * s) * np.array([2.5, -1.5])
    return shapes, mesh, vertices


def test_lottie_validates_against_the_specification_schema(scene) -> None:
    doc = lottie_animation(*scene, SIZE, FPS)
    assert schema_errors(doc) == []
    broken = json.loads(json.dumps(doc))
    broken["layers"][0]["shapes"][0]["ks"]["k"][0]["s"] = [{"v": [[0, 0]]}]  # no tangents
    del broken["fr"]
    assert len(schema_errors(broken)) >= 2  # the validator does catch what is wrong


def test_timing_layers_and_keyframes(scene) -> None:
    shapes, mesh, vertices = scene
    doc = lottie_animation(shapes, mesh, vertices, SIZE, FPS, precision=3)
    assert (doc["fr"], doc["ip"], doc["op"], doc["w"], doc["h"]) == (FPS, 0, N, SIZE, SIZE)
    drawn = [k for k, s in enumerate(shapes) if s.attributes.get("display") != "none"]
    assert [layer["nm"] for layer in doc["layers"]] == [f"shape {k}" for k in reversed(drawn)]  # top first
    assert all(layer["ip"] == 0 and layer["op"] == N for layer in doc["layers"])
    first = doc["layers"][-1]  # the bottom layer: the first shape, a closed cubic/line/quadratic path
    keys = first["shapes"][0]["ks"]["k"]
    assert [k["t"] for k in keys] == list(range(N + 1))
    assert keys[-1]["s"] == keys[0]["s"]  # the loop closes on frame 0
    pts = [deformed_shape_points(shapes, mesh, vertices[k])[0] for k in range(N)]
    for k in range(N):
        bez = keys[k]["s"][0]
        assert bez["c"] is True
        # vertices: the anchors M, C end, L end, Q end (then a closing line)
        np.testing.assert_allclose(bez["v"], pts[k][[0, 3, 4, 6]], atol=6e-4)
        np.testing.assert_allclose(bez["o"][0], pts[k][1] - pts[k][0], atol=1e-3)  # C's first handle
    ring = doc["layers"][-2]["shapes"]  # the even-odd ring: two subpaths, stroke above fill
    assert [item["ty"] for item in ring] == ["sh", "sh", "st", "fl"] and ring[3]["r"] == 2
    assert ring[2]["lj"] == 2 and ring[2]["w"]["k"] == pytest.approx(2.0)
    circle = doc["layers"][-3]
    assert [item["ty"] for item in circle["shapes"]] == ["sh", "fl", "st"]  # paint-order: stroke below
    assert circle["ks"]["o"]["k"] == pytest.approx(70.0)
    dashed = doc["layers"][0]["shapes"]
    assert [d["n"] for d in dashed[-1]["d"]] == ["d", "g", "o"] and dashed[-1]["lc"] == 1
    assert doc["layers"][1]["shapes"][-1]["lc"] == 2


def test_static_shapes_are_written_static(scene) -> None:
    shapes, mesh, vertices = scene
    still = np.repeat(mesh.vertices[None], N, axis=0)
    doc = lottie_animation(shapes, mesh, still, SIZE, FPS)
    paths = [item for layer in doc["layers"] for item in layer["shapes"] if item["ty"] == "sh"]
    assert paths and all(p["ks"]["a"] == 0 for p in paths)


@pytest.mark.parametrize("precision", [2, 3])
def test_rlottie_renders_the_vector_frames(scene, precision: int) -> None:
    shapes, mesh, vertices = scene
    text = json.dumps(lottie_animation(shapes, mesh, vertices, SIZE, FPS, precision=precision))
    ks = [0, N // 2, N - 1]
    got = rlottie_frames(text, ks, SIZE)
    for j, k in enumerate(ks):
        rgba = render_svg_string(frame_svg_string(shapes, mesh, vertices[k], SIZE), SIZE, SIZE)
        want = rgba[..., :3] + 1.0 - rgba[..., 3:]
        assert_pictures_match(got[j], want, mean=1.5, most_off=100, what=k)
    assert np.abs(got[0] - got[1]).mean() > 2.0 / 255  # and the frames do move


def test_write_lottie_is_compact_json(scene, tmp_path: Path) -> None:
    path = write_lottie(*scene, SIZE, FPS, tmp_path / "animation.json", precision=2)
    text = path.read_text(encoding="utf-8")
    assert json.loads(text)["op"] == N and ": " not in text and ", " not in text
    coords = [float(x) for x in __import__("re").findall(r"-?\d+\.\d+", text)]
    assert all(abs(round(x, 2) - x) < 1e-9 for x in coords[:2000] if abs(x) > 1)  # ≤ 2 decimals


def test_bad_arguments_are_refused(scene) -> None:
    shapes, mesh, vertices = scene
    with pytest.raises(ValueError, match="fps"):
        lottie_animation(shapes, mesh, vertices, SIZE, 0.0)
    with pytest.raises(ValueError, match="vertices"):
        lottie_animation(shapes, mesh, vertices[0], SIZE, FPS)
    with pytest.raises(ValueError, match="NaN"):
        lottie_animation(shapes, mesh, np.full_like(vertices, np.nan), SIZE, FPS)
