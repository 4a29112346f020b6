"""The bundled example character (src/flexiclip/examples/pip.svg + pip_rig.json)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
import resvg_py
from PIL import Image
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

import flexiclip
from flexiclip.svg.security import parse_svg_safely, read_svg_bytes
from flexiclip.rig.resolve import resolve_rig
from flexiclip.rig.rig_json import load_rig_json
from flexiclip.rig.validate import validate_rig

EXAMPLES = Path(flexiclip.__file__).parent / "examples"
SVG, RIG = EXAMPLES / "pip.svg", EXAMPLES / "pip_rig.json"
SIZE, SS = 256, 4
NS = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def alpha() -> np.ndarray:
    png = resvg_py.svg_to_bytes(svg_path=str(SVG), width=SIZE * SS, height=SIZE * SS)
    return np.asarray(Image.open(io.BytesIO(bytes(png))).convert("RGBA"), dtype=np.float64)[..., 3] / 255.0


def _num_paths() -> int:
    return len(parse_svg_safely(read_svg_bytes(SVG), SVG.name).findall(f".//{NS}path"))


def test_example_svg_is_plain_flat_vector_art() -> None:
    root = parse_svg_safely(read_svg_bytes(SVG), SVG.name)
    assert root.get("viewBox") == "0 0 256 256"
    tags = {el.tag.rsplit("}", 1)[-1] for el in root.iter()}
    assert tags == {"svg", "path"}  # no gradients, filters, text, images, groups
    paths = root.findall(f"{NS}path")
    assert 10 <= len(paths) <= 25
    assert sum(p.get("stroke") not in (None, "none") for p in paths) >= len(paths) // 2  # dark outlines


def test_example_rig_loads_and_validates() -> None:
    rig = load_rig_json(RIG, SIZE)
    validate_rig(rig, SIZE, _num_paths())
    assert 9 <= rig.num_keypoints <= 13
    m = rig.num_keypoints
    graph = coo_matrix((np.ones(len(rig.edges)), (rig.edges[:, 0], rig.edges[:, 1])), shape=(m, m))
    assert connected_components(graph, directed=False)[0] == 1
    assert len(rig.edges) == m - 1  # a tree: no redundant bones
    assert load_rig_json(RIG, 512).keypoints == pytest.approx(2 * rig.keypoints)


def test_example_rig_is_discovered_beside_the_svg() -> None:
    rig = resolve_rig(SVG, size=SIZE, num_shapes=_num_paths())
    assert rig is not None and rig.source == "json"
    np.testing.assert_array_equal(rig.keypoints, load_rig_json(RIG, SIZE).keypoints)


def test_example_keypoints_and_bones_lie_inside_the_drawing(alpha: np.ndarray) -> None:
    rig = load_rig_json(RIG, SIZE)
    px = (rig.keypoints * SS).astype(int)
    assert (alpha[px[:, 1], px[:, 0]] > 0.5).all()
    for i, j in rig.edges:  # every bone runs through the character, not across empty space
        t = np.linspace(0.0, 1.0, 25)[:, None]
        seg = ((1 - t) * rig.keypoints[i] + t * rig.keypoints[j]) * SS
        assert (alpha[seg[:, 1].astype(int), seg[:, 0].astype(int)] > 0.5).all(), (i, j)


def test_example_fills_the_canvas_and_limbs_stand_free(alpha: np.ndarray) -> None:
    rows, cols = np.nonzero(alpha > 0.5)
    assert np.ptp(rows) > 0.8 * SIZE * SS and np.ptp(cols) > 0.5 * SIZE * SS
    rig = load_rig_json(RIG, SIZE)
    hands = rig.keypoints[np.argsort(rig.keypoints[:, 0])[[0, -1]]]  # leftmost and rightmost keypoints
    chest_x = rig.keypoints[1, 0]
    # between each hand and the body there is background: the arms are held away from the body
    for hx, hy in hands:
        xs = np.linspace(hx, chest_x, 60)
        line = alpha[int(hy * SS), (xs * SS).astype(int)]
        assert (line < 0.5).any()
