"""The project's own cliparts (src/flexiclip/examples/cliparts): drawings, rigs, meshes, short runs."""

from __future__ import annotations

import fnmatch
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest
import resvg_py
from PIL import Image
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from flexiclip.clipart.load import load
from flexiclip.svg.document import parse_svg_shapes
from flexiclip.mesh.build_mesh import build_mesh
from flexiclip.rig.rig_json import load_rig_json
from flexiclip.rig.validate import validate_rig
from flexiclip.svg.security import parse_svg_safely, read_svg_bytes
from flexiclip.train.animate import animate

from tests._support.cliparts import BUNDLED, EXAMPLES, REPO, ClipartCase, bundled_cliparts, skeleton_components
from tests._support.runs import tiny_config

OWN = [c for c in bundled_cliparts() if c.svg.parent.name == "cliparts"]
SIZE, SS = 256, 2


def _alpha(svg: Path) -> np.ndarray:
    png = resvg_py.svg_to_bytes(svg_path=str(svg), width=SIZE * SS, height=SIZE * SS)
    return np.asarray(Image.open(io.BytesIO(bytes(png))).convert("RGBA"), dtype=np.float64)[..., 3] / 255.0


def test_the_six_kinds_are_there() -> None:
    assert {c.name for c in OWN} >= {"girl", "dog", "bird", "robot", "teacup", "octopus"}
    for c in OWN:
        assert c.rig_file.is_file(), f"{c.name}: no {c.rig_file.name}"


def test_package_data_ships_every_clipart() -> None:
    text = (REPO / "pyproject.toml").read_text()
    section = text[text.index("[tool.setuptools.package-data]"):]
    globs = re.findall(r'"([^"]+)"', re.search(r"^flexiclip\s*=\s*\[(.*?)\]", section, re.M | re.S).group(1))
    assert globs
    package = EXAMPLES.parent
    for f in [c.svg for c in OWN] + [c.rig_file for c in OWN]:
        rel = f.relative_to(package).as_posix()
        assert any(fnmatch.fnmatch(rel, g) for g in globs), f"{rel} is not in pyproject's package-data"


@pytest.mark.parametrize("case", OWN, ids=str)
def test_drawing_and_rig_agree(case: ClipartCase) -> None:
    root = parse_svg_safely(read_svg_bytes(case.svg), case.svg.name)  # safe parse: no DOCTYPE, no external refs
    assert root.get("viewBox") == "0 0 256 256"
    shapes = parse_svg_shapes(case.svg.read_bytes(), SIZE, case.svg.name)
    rig = load_rig_json(case.rig_file, SIZE)
    validate_rig(rig, SIZE, len(shapes))
    assert 8 <= rig.num_keypoints <= 16
    assert skeleton_components(rig.num_keypoints, rig.edges) == 1 and len(rig.edges) == rig.num_keypoints - 1  # a tree
    # every keypoint sits on a painted pixel of the drawing (on a joint, not beside it)
    alpha = _alpha(case.svg)
    rows, cols = (rig.keypoints[:, 1] * SS).astype(int), (rig.keypoints[:, 0] * SS).astype(int)
    assert (alpha[rows, cols] > 0.5).all(), np.flatnonzero(alpha[rows, cols] <= 0.5)


def test_limbs_have_the_joints_their_kind_needs() -> None:
    def leaves(name: str) -> int:
        rig = load_rig_json(BUNDLED[name].rig_file, SIZE)
        return int((np.bincount(rig.edges.ravel(), minlength=rig.num_keypoints) == 1).sum())

    assert leaves("girl") == 5  # head, two hands, two feet
    assert leaves("dog") == 6  # nose, tail tip, four paws
    assert leaves("octopus") == 5  # crown and four tentacle tips


def test_robot_layers_overlap() -> None:
    clip = load(BUNDLED["robot"].svg, size=128, supersample=1)
    assert [la.name for la in clip.rig.layers] == ["body", "front_arm"]
    back, front = clip.textures[0, ..., 3] > 0.5, clip.textures[1, ..., 3] > 0.5
    assert (back & front).sum() > 100  # the arm crosses in front of the body
    shared = set(clip.rig.layers[0].keypoint_ids) & set(clip.rig.layers[1].keypoint_ids)
    assert shared == {6}  # the shoulder joins the two layers
    mesh = build_mesh(clip)
    assert mesh.num_layers == 2 and (mesh.face_layer == 1).sum() > 0


def test_teacup_has_separate_parts_and_a_hole() -> None:
    clip = load(BUNDLED["teacup"].svg, size=SIZE)
    mesh = build_mesh(clip)
    v, f = mesh.num_vertices, mesh.faces
    adj = coo_matrix((np.ones(3 * len(f)), (f.ravel(), np.roll(f, 1, axis=1).ravel())), shape=(v, v))
    parts = int(connected_components(adj, directed=False)[0])
    assert parts == 4  # cup with saucer, three steam wisps
    # Euler characteristic of a triangulated planar region: V − E + F = parts − holes
    edges = {tuple(sorted(e)) for t in f.tolist() for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    holes = parts - (v - len(edges) + len(f))
    assert holes >= 1  # the handle's ring
    # the hole is empty in the drawing too: its centre is transparent
    assert clip.alpha[148 * clip.supersample, 184 * clip.supersample] < 0.05


def test_octopus_is_shaded_with_gradients_and_a_filter() -> None:
    root = parse_svg_safely(read_svg_bytes(BUNDLED["octopus"].svg), "octopus.svg")
    tags = {el.tag.rsplit("}", 1)[-1] for el in root.iter()}
    assert {"linearGradient", "radialGradient", "filter", "feGaussianBlur"} <= tags
    text = BUNDLED["octopus"].svg.read_text()
    assert 'fill="url(#head)"' in text and 'stroke="url(#tentacle)"' in text and 'filter="url(#shadow)"' in text


@pytest.mark.parametrize("case", bundled_cliparts(), ids=str)
def test_short_keyframes_run(case: ClipartCase, tmp_path: Path) -> None:
    rig = load_rig_json(case.rig_file, 64)
    tip = int(np.flatnonzero(np.bincount(rig.edges.ravel(), minlength=rig.num_keypoints) == 1)[-1])
    poses = {"format": "flexiclip-keyframes", "version": 1, "size": 64, "loop": True,
             "keyframes": [{"t": 0.0, "offsets": {}}, {"t": 0.5, "offsets": {str(tip): [3.0, -3.0]}}]}
    (tmp_path / "poses.json").write_text(json.dumps(poses))
    cfg = tiny_config(tmp_path / "run", clipart=case.svg, size=64, frames=4, face_area=0.0025, prompt="moves",
                      guidance="keyframes", keyframes=str(tmp_path / "poses.json"))
    cfg.optim.steps, cfg.optim.warmup_steps = 3, 1
    animate(cfg, progress=False)
    run = tmp_path / "run"
    traj = np.asarray(json.loads((run / "trajectories.json").read_text())["keypoints"])
    assert traj.shape == (4, rig.num_keypoints, 2) and np.isfinite(traj).all()
    np.testing.assert_allclose(traj[0], rig.keypoints, atol=1e-3)  # frame 0 is the rest pose
    assert len(sorted((run / "frames").glob("frame_*.png"))) == 4 and (run / "animation.gif").is_file()
    losses = [json.loads(line)["total"] for line in (run / "log.jsonl").read_text().splitlines()]
    assert len(losses) == 3 and all(np.isfinite(losses))


def test_robot_wave_keyframes_load_onto_its_rig() -> None:
    from flexiclip.guidance.keyframes import load_keyframes

    rig = load_rig_json(BUNDLED["robot"].rig_file, SIZE)
    times, poses, loop = load_keyframes(EXAMPLES / "cliparts" / "robot_wave_keyframes.json", rig.keypoints, SIZE)
    assert loop and poses.shape[1:] == rig.keypoints.shape
    moved = np.linalg.norm(poses - rig.keypoints, axis=-1).max(axis=0)
    assert set(np.flatnonzero(moved > 1.0).tolist()) == {4, 5, 7, 8}  # both arms
