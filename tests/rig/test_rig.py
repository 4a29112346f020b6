"""Rig readers (AniClipart, rig.json), discovery, validation and resolution."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from flexiclip.svg.document import parse_svg_shapes
from flexiclip.errors import InputError, RigError
from flexiclip.rig.aniclipart import read_keypoint_svg, read_layer_json, read_skeleton_txt
from flexiclip.rig.discover import discover_rig_files
from flexiclip.rig.resolve import minimum_spanning_tree_edges, resolve_rig
from flexiclip.rig.rig import Layer, Rig
from flexiclip.rig.rig_json import load_rig_json, save_rig_json
from flexiclip.rig.validate import validate_rig

from tests._support.cliparts import BUNDLED, CLIPARTS, ClipartCase, skeleton_components, write_aniclipart_copy

# Shared AniClipart samples (extra data when ../shared exists); man_dance has 13 <circle>
# tags but one sits inside an XML comment. Bundled cliparts are checked against their rig.json.
KEYPOINTS = {"bat2": 5, "dolphin2": 9, "man_dance": 12, "man_jump": 13, "man_rap": 13, "woman_wave": 13}
EDGES = {"bat2": 4, "dolphin2": 8, "man_dance": 13, "man_jump": 14, "man_rap": 14, "woman_wave": 14}
ROBOT_SHAPES = 18
NO_EDGES = np.zeros((0, 2), np.int64)


def _svg(body: str, viewbox: str = "0 0 100 100") -> str:
    return f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{viewbox}">{body}</svg>'


# ----------------------------------------------------------------------------- AniClipart readers


@pytest.fixture(scope="module")
def aniclipart(tmp_path_factory: pytest.TempPathFactory):
    """``case -> NAME_scaled.svg`` of the case in AniClipart's file format (bundled ones written once)."""
    root = tmp_path_factory.mktemp("aniclipart")
    return lambda case: write_aniclipart_copy(case, root / case.name)


def _expected(case: ClipartCase) -> tuple[int, int]:
    """Number of keypoints and of skeleton edges the case's rig has."""
    if case.source == "shared":
        return KEYPOINTS[case.name], EDGES[case.name]
    rig = load_rig_json(case.rig_file, 256)
    return rig.num_keypoints, len(rig.edges)


@pytest.mark.parametrize("case", CLIPARTS, ids=str)
def test_keypoint_svg_both_resolutions_agree(aniclipart, case: ClipartCase) -> None:
    name, folder = case.name, aniclipart(case).parent
    full = read_keypoint_svg(folder / f"{name}_keypoint.svg", 256)
    scaled = read_keypoint_svg(folder / f"{name}_keypoint_scaled.svg", 256)
    assert full.shape == scaled.shape == (_expected(case)[0], 2)
    if case.source == "bundled":
        np.testing.assert_allclose(scaled, load_rig_json(case.rig_file, 256).keypoints, atol=1e-9)
    assert full.dtype == np.float64
    np.testing.assert_allclose(full, scaled, atol=1e-4)
    assert ((full >= 0) & (full <= 256)).all()
    # the same file on a canvas twice as large gives twice the coordinates
    np.testing.assert_allclose(read_keypoint_svg(folder / f"{name}_keypoint_scaled.svg", 512), 2 * scaled, atol=1e-9)


def test_commented_circle_is_dropped(aniclipart, tmp_path: Path) -> None:
    # as in AniClipart's man_dance: one <circle> of the keypoint file sits inside an XML comment
    case = BUNDLED["girl"]
    text = (aniclipart(case).parent / "girl_keypoint_scaled.svg").read_text()
    lines = text.splitlines()
    lines.insert(4, '<!-- <circle fill="red" cx="157.5" cy="97.5" r="3.2"/> -->')
    (tmp_path / "k.svg").write_text("\n".join(lines))
    kp = read_keypoint_svg(tmp_path / "k.svg", 256)
    expected = load_rig_json(case.rig_file, 256).keypoints
    assert kp.shape == expected.shape
    assert np.linalg.norm(kp - [157.5, 97.5], axis=1).min() > 1.0
    np.testing.assert_allclose(kp, expected)  # the circles after the comment keep their order


def test_keypoint_svg_applies_transforms_and_viewbox(tmp_path: Path) -> None:
    p = tmp_path / "k.svg"
    p.write_text(_svg('<g transform="translate(10,20) scale(2)"><circle cx="1" cy="2" r="1"/></g>'
                      '<defs><circle cx="5" cy="5"/></defs><circle cx="50px" cy="0"/>'))
    kp = read_keypoint_svg(p, 200)  # view box 100 → canvas 200: factor 2
    np.testing.assert_allclose(kp, [[24.0, 48.0], [100.0, 0.0]])
    p.write_text(_svg('<circle cx="100" cy="50"/>', viewbox="0 0 200 100"))  # wide: centred vertically
    np.testing.assert_allclose(read_keypoint_svg(p, 100), [[50.0, 50.0]])


def test_keypoint_svg_errors(tmp_path: Path) -> None:
    p = tmp_path / "k.svg"
    p.write_text(_svg("<!-- <circle cx='1' cy='1'/> --><rect x='1' y='1' width='2' height='2'/>"))
    with pytest.raises(RigError, match="no <circle> keypoints"):
        read_keypoint_svg(p, 256)
    p.write_text(_svg('<circle cx="3em" cy="1"/>'))
    with pytest.raises(RigError, match="non-numeric centre"):
        read_keypoint_svg(p, 256)
    with pytest.raises(InputError, match="file not found"):
        read_keypoint_svg(tmp_path / "missing.svg", 256)


@pytest.mark.parametrize("case", CLIPARTS, ids=str)
def test_skeleton_txt_on_cliparts(aniclipart, case: ClipartCase) -> None:
    m, e = _expected(case)
    edges = read_skeleton_txt(aniclipart(case).parent / f"{case.name}_skeleton.txt", m)
    assert edges.shape == (e, 2) and edges.dtype == np.int64
    assert edges.min() >= 0 and edges.max() < m
    assert skeleton_components(m, edges) == 1
    if case.source == "bundled":
        np.testing.assert_array_equal(edges, load_rig_json(case.rig_file, 256).edges)


def test_skeleton_txt_comments_and_errors(tmp_path: Path) -> None:
    p = tmp_path / "s.txt"
    p.write_text("# edges\n0 1\n\n1,2  # trailing comment\n")
    np.testing.assert_array_equal(read_skeleton_txt(p, 3), [[0, 1], [1, 2]])
    p.write_text("0 1\n1 x\n")
    with pytest.raises(RigError, match="line 2: expected two keypoint indices"):
        read_skeleton_txt(p, 3)
    p.write_text("0 1\n\n1 7\n")
    with pytest.raises(RigError, match="line 3: keypoint index 7 does not exist"):
        read_skeleton_txt(p, 3)


@pytest.mark.parametrize("case", [c for c in CLIPARTS if c.layered], ids=str)
def test_layer_json_on_layered_cliparts(aniclipart, case: ClipartCase) -> None:
    svg = aniclipart(case)
    num_shapes = len(parse_svg_shapes(svg.read_bytes(), 256))
    layers = read_layer_json(svg.parent / f"{case.name}_layer.json", num_shapes, _expected(case)[0])
    # every shape in exactly one layer, indices now 0-based
    assert sorted(s for la in layers for s in la.shape_ids) == list(range(num_shapes))
    if case.source == "bundled":
        assert layers == load_rig_json(case.rig_file, 256).layers
    else:  # man_rap
        assert [la.name for la in layers] == ["layer_0", "layer_1"]
        assert sorted(layers[0].shape_ids) == list(range(14)) and sorted(layers[1].shape_ids) == list(range(14, 19))
        assert layers[0].keypoint_ids == [0, 1, 2, 3, 4, 5, 7, 8, 9, 10, 11, 12]
        assert layers[1].keypoint_ids == [4, 6]


def test_layer_json_errors(tmp_path: Path) -> None:
    p = tmp_path / "l.json"
    p.write_text('[{"path_index": [1], "layer": "a", "control_index": [1]')
    with pytest.raises(RigError, match="not valid JSON"):
        read_layer_json(p, 3, 3)
    p.write_text('[{"path_index": [1], "layer": "a"}]')
    with pytest.raises(RigError, match="no 'control_index' key"):
        read_layer_json(p, 3, 3)
    p.write_text('[{"path_index": [0], "layer": "a", "control_index": [1]}]')  # 1-based: 0 is invalid
    with pytest.raises(RigError, match="path_index: index 0 is out of range"):
        read_layer_json(p, 3, 3)
    p.write_text('[{"path_index": [1], "layer": "a", "control_index": [4]}]')
    with pytest.raises(RigError, match="control_index: index 4 is out of range"):
        read_layer_json(p, 3, 3)


# ----------------------------------------------------------------------------- rig.json


def _rig() -> Rig:
    kp = np.array([[10.5, 20.25], [100.0, 30.0], [60.0, 200.0]])
    return Rig(kp, np.array([[0, 1], [1, 2]]), [Layer("body", [0, 2], [0, 1]), Layer("arm", [1], [1, 2])], "json")


def test_rig_json_round_trip_and_rescale(tmp_path: Path) -> None:
    rig, p = _rig(), tmp_path / "rig.json"
    save_rig_json(rig, p, 256)
    assert json.loads(p.read_text())["format"] == "flexiclip-rig"
    back = load_rig_json(p, 256)
    np.testing.assert_array_equal(back.keypoints, rig.keypoints)
    np.testing.assert_array_equal(back.edges, rig.edges)
    assert back.edges.dtype == np.int64 and back.layers == rig.layers and back.source == "json"
    np.testing.assert_allclose(load_rig_json(p, 512).keypoints, 2 * rig.keypoints)
    np.testing.assert_allclose(load_rig_json(p, 128).keypoints, 0.5 * rig.keypoints)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"format": "other"}, "expected 'flexiclip-rig'"),
        ({"version": 99}, "newer than this FlexiClip reads"),
        ({"size": 0}, "'size' must be"),
        ({"keypoints": [[1, 2], [3]]}, "'keypoints' must be a list"),
        ({"edges": [[0, 5]]}, "bad keypoint index"),
        ({"edges": [[1, 1]]}, "to itself"),
        ({"layers": [{"name": "x", "shape_ids": [0], "keypoint_ids": [9]}]}, "keypoint index 9 is out of range"),
    ],
)
def test_rig_json_malformed(tmp_path: Path, change: dict, message: str) -> None:
    data = {"format": "flexiclip-rig", "version": 1, "size": 256, "keypoints": [[1, 2], [3, 4]], "edges": [[0, 1]]}
    p = tmp_path / "rig.json"
    p.write_text(json.dumps({**data, **change}))
    with pytest.raises(RigError, match=message):
        load_rig_json(p, 256)


def test_rig_json_not_json(tmp_path: Path) -> None:
    p = tmp_path / "rig.json"
    p.write_text("{not json")
    with pytest.raises(RigError, match="not a valid JSON rig file"):
        load_rig_json(p, 256)


# ----------------------------------------------------------------------------- discovery


def test_discover_prefers_matching_resolution(aniclipart) -> None:
    folder = aniclipart(BUNDLED["robot"]).parent
    scaled = discover_rig_files(folder / "robot_scaled.svg")
    assert scaled == {
        "keypoints": folder / "robot_keypoint_scaled.svg",
        "skeleton": folder / "robot_skeleton.txt",
        "layers": folder / "robot_layer.json",
    }
    assert discover_rig_files(folder / "robot.svg")["keypoints"] == folder / "robot_keypoint.svg"
    assert "layers" not in discover_rig_files(aniclipart(BUNDLED["girl"]).parent / "girl.svg")


def test_discover_fallbacks_and_rig_json(tmp_path: Path) -> None:
    (tmp_path / "cat_keypoint.svg").write_text(_svg('<circle cx="1" cy="1"/>'))
    assert discover_rig_files(tmp_path / "cat_scaled.svg") == {"keypoints": tmp_path / "cat_keypoint.svg"}
    (tmp_path / "cat.rig.json").write_text("{}")
    assert discover_rig_files(tmp_path / "cat.png")["rig_json"] == tmp_path / "cat.rig.json"
    (tmp_path / "cat_rig.json").write_text("{}")
    assert discover_rig_files(tmp_path / "cat.svg")["rig_json"] == tmp_path / "cat_rig.json"
    assert discover_rig_files(tmp_path / "dog.svg") == {}


# ----------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("rig", "message"),
    [
        (Rig(np.zeros((0, 2)), np.zeros((0, 2), np.int64)), "zero keypoints"),
        (Rig(np.array([[1.0, np.nan]]), np.zeros((0, 2), np.int64)), "keypoint 0 is not finite"),
        (Rig(np.array([[1.0, 1.0], [300.0, 5.0]]), np.zeros((0, 2), np.int64)), "keypoint 1 at .* outside the 256x256"),
        (Rig(np.array([[1.0, 1.0], [5.0, 5.0]]), np.array([[0, 2]])), "edge 0 .* bad keypoint index"),
        (Rig(np.array([[1.0, 1.0], [5.0, 5.0]]), np.array([[0, 1], [1, 1]])), "edge 1 joins keypoint 1 to itself"),
        (Rig(np.array([[1.0, 1.0], [1.0, 1.0]]), np.zeros((0, 2), np.int64)), "keypoints 0 and 1 are duplicates"),
        (Rig(np.array([[1.0, 1.0]]), NO_EDGES, [Layer("a", [4], [0])]), "shape index 4 is out of range"),
        (Rig(np.array([[1.0, 1.0]]), NO_EDGES, [Layer("a", [0], [1])]), "keypoint index 1 is out of range"),
        (Rig(np.array([[1.0, 1.0]]), NO_EDGES, [Layer("a", [0, 1], [0]), Layer("b", [2, 1], [0])]),
         "shape 1 is in both layer 0 and layer 1"),
    ],
)
def test_validate_rig_errors(rig: Rig, message: str) -> None:
    with pytest.raises(RigError, match=message) as info:
        validate_rig(rig, 256, 3)
    assert "\n" not in str(info.value)


def test_validate_rig_accepts_good_rig() -> None:
    validate_rig(_rig(), 256, 3)
    validate_rig(Rig(np.array([[0.0, 0.0], [256.0, 256.0]]), np.zeros((0, 2), np.int64)), 256, 0)  # corners allowed


# ----------------------------------------------------------------------------- resolution


def test_resolve_discovers_aniclipart(aniclipart) -> None:
    folder = aniclipart(BUNDLED["robot"]).parent
    rig = resolve_rig(folder / "robot_scaled.svg", size=256, num_shapes=ROBOT_SHAPES)
    assert rig is not None and rig.source == "aniclipart"
    np.testing.assert_allclose(rig.keypoints, read_keypoint_svg(folder / "robot_keypoint_scaled.svg", 256))
    np.testing.assert_array_equal(rig.edges, read_skeleton_txt(folder / "robot_skeleton.txt", 13))
    assert rig.layers == load_rig_json(BUNDLED["robot"].rig_file, 256).layers


def test_resolve_explicit_arguments_win(aniclipart, tmp_path: Path) -> None:
    clipart = aniclipart(BUNDLED["robot"])
    own = tmp_path / "own.json"
    half = _rig()
    half.keypoints = half.keypoints / 2
    save_rig_json(half, own, 128)  # other canvas size: rescaled on load
    rig = resolve_rig(clipart, size=256, num_shapes=ROBOT_SHAPES, keypoints=own)
    assert rig is not None and rig.num_keypoints == 3 and len(rig.layers) == 2  # the discovered 13 are ignored
    np.testing.assert_allclose(rig.keypoints, _rig().keypoints)
    skel = tmp_path / "s.txt"
    skel.write_text("0 2\n")
    rig = resolve_rig(clipart, size=256, num_shapes=ROBOT_SHAPES, rig_json=own, skeleton=skel)
    assert rig is not None
    np.testing.assert_array_equal(rig.edges, [[0, 2]])
    given = _rig()
    rig = resolve_rig(clipart, size=256, num_shapes=3, rig_json=given, skeleton=skel)
    assert rig is not None and rig.edges.tolist() == [[0, 2]] and given.edges.tolist() == [[0, 1], [1, 2]]


def test_resolve_minimum_spanning_tree_without_skeleton(tmp_path: Path) -> None:
    clipart = tmp_path / "fox.svg"
    (tmp_path / "fox_keypoint.svg").write_text(
        _svg("".join(f'<circle cx="{x}" cy="{y}"/>' for x, y in [(10, 10), (90, 10), (30, 10), (60, 10), (60, 80)]))
    )
    rig = resolve_rig(clipart, size=100, num_shapes=1)
    assert rig is not None and rig.source == "aniclipart"
    # points on a line chain in x order; the off-line point joins its nearest neighbour
    assert {tuple(e) for e in rig.edges.tolist()} == {(0, 2), (2, 3), (1, 3), (3, 4)}
    pts = np.random.default_rng(0).uniform(0, 100, (12, 2))
    mst = minimum_spanning_tree_edges(pts)
    assert mst.shape == (11, 2) and skeleton_components(12, mst) == 1


def test_resolve_nothing_found_and_errors(tmp_path: Path) -> None:
    clipart = tmp_path / "cow.svg"
    assert resolve_rig(clipart, size=256, num_shapes=1) is None
    with pytest.raises(InputError, match="file not found: .*nope.svg"):
        resolve_rig(clipart, size=256, num_shapes=1, keypoints=tmp_path / "nope.svg")
    skel = tmp_path / "s.txt"
    skel.write_text("0 1\n")
    with pytest.raises(RigError, match="no keypoints were found"):
        resolve_rig(clipart, size=256, num_shapes=1, skeleton=skel)
    kp = tmp_path / "k.svg"
    kp.write_text(_svg('<circle cx="5" cy="5"/><circle cx="150" cy="5"/>'))  # 150 > view box 100
    with pytest.raises(RigError, match="keypoint 1 at .* outside"):
        resolve_rig(clipart, size=256, num_shapes=1, keypoints=kp)
    with pytest.raises(InputError, match="not both"):
        resolve_rig(clipart, size=256, num_shapes=1, keypoints=kp, rig_json=_rig())
    other = tmp_path / "k.txt"
    shutil.copy(kp, other)
    with pytest.raises(InputError, match="keypoints must be an AniClipart"):
        resolve_rig(clipart, size=256, num_shapes=1, keypoints=other)
