"""`flexiclip prepare` end to end: outputs, acceptance properties, and bad input at the CLI."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from flexiclip.clipart.load import load
from flexiclip.cli import main
from flexiclip.examples import example_path
from flexiclip.api import prepare
from flexiclip.mesh.mesh_io import load_mesh_npz
from flexiclip.rig.rig_json import load_rig_json

from tests._support.cliparts import CLIPARTS, REPO, ClipartCase
from tests._support.meshes import triangle_angles, assert_points_in_or_near_their_faces




def check_mesh_acceptance(res, min_angle: float = 20.0) -> None:
    mesh, rig = res.mesh, res.clipart.rig
    np.testing.assert_array_equal(mesh.vertices[mesh.keypoint_ids], rig.keypoints)
    assert_points_in_or_near_their_faces(mesh, res.clipart.size)
    assert len(mesh.point_face) == sum(len(s.points) for s in res.clipart.shapes)
    assert float(triangle_angles(mesh.vertices, mesh.faces).min()) >= min_angle - 1e-6
    t = mesh.vertices[mesh.faces]
    e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    area = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    assert area.min() > 1e-8


def test_prepare_writes_rig_mesh_and_preview(tmp_path):
    assert main(["prepare", str(example_path("pip.svg")), "--out", str(tmp_path)]) == 0
    mesh = load_mesh_npz(tmp_path / "mesh.npz")
    rig = load_rig_json(tmp_path / "rig.json", 256)
    np.testing.assert_array_equal(mesh.vertices[mesh.keypoint_ids], rig.keypoints)
    clipart = load(example_path("pip.svg"), size=256)
    check_mesh_acceptance(SimpleNamespace(mesh=mesh, clipart=clipart))  # the written mesh, not an in-memory one
    from PIL import Image

    preview = Image.open(tmp_path / "mesh.png").convert("RGB")
    assert preview.size == (768, 768)
    # not blank: where the clipart is, the preview shows it (and the mesh), not white paper
    alpha = np.asarray(Image.fromarray((clipart.alpha * 255).astype(np.uint8)).resize(preview.size)) / 255.0
    ink = np.abs(np.asarray(preview, dtype=np.float64) - 255.0).max(axis=-1) > 24
    assert alpha.mean() > 0.1
    assert ink[alpha > 0.99].mean() > 0.8, ink[alpha > 0.99].mean()
    assert ink[alpha > 0.99].mean() > 2 * ink[alpha < 0.01].mean()  # and more there than elsewhere


@pytest.mark.parametrize("case", CLIPARTS, ids=str)
@pytest.mark.parametrize("auto", [False, True], ids=["own-rig", "auto-rig"])
def test_prepare_on_cliparts(tmp_path: Path, case: ClipartCase, auto: bool) -> None:
    res = prepare(case.svg, tmp_path, auto_rig=auto)
    assert res.clipart.rig.source == ("auto" if auto else case.rig_source)
    check_mesh_acceptance(res)


SVG_HEAD = '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 256 256">'
BLOB = SVG_HEAD + '<circle cx="128" cy="128" r="60" fill="#f80"/></svg>'


def bad_inputs(tmp: Path) -> dict[str, tuple[list[str], str]]:
    """name -> (extra CLI args, expected message fragment); files are written into tmp."""
    def w(name: str, text: str | bytes) -> str:
        p = tmp / name
        p.write_bytes(text if isinstance(text, bytes) else text.encode())
        return str(p)

    blob = w("blob.svg", BLOB)
    return {
        "missing file": ([str(tmp / "nope.svg")], "file not found"),
        "unsupported extension": ([w("x.gif", b"GIF89a")], "unsupported file type"),
        "not XML": ([w("bad.svg", "this is not xml <<<")], "not a well-formed"),
        "not an image": ([w("bad.png", b"definitely not a png")], "not"),
        "entity declaration": ([w("lol.svg", '<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY a "aaaa">'
                                 '<!ENTITY b "&a;&a;&a;">]><svg xmlns="http://www.w3.org/2000/svg">&b;</svg>')],
                               "DOCTYPE/entity"),
        "external reference": ([w("ext.svg", SVG_HEAD + '<image href="file:///etc/passwd"/>'
                                 '<circle cx="9" cy="9" r="5"/></svg>')], "external reference"),
        "over size limit": ([blob, "--max-svg-mb", "0.00001"], "SVG limit"),
        "too many path commands": ([blob, "--max-path-commands", "1"], "command"),
        "empty drawing": ([w("empty.svg", SVG_HEAD + "</svg>")], "empty"),
        "fully transparent": ([w("clear.svg", SVG_HEAD + '<circle cx="128" cy="128" r="60" opacity="0"/></svg>')],
                              "transparent"),
        "zero keypoints": ([blob, "--keypoints", w("k0.svg", SVG_HEAD + "</svg>")], "keypoint"),
        "keypoint outside canvas": ([blob, "--keypoints", w("k1.svg", SVG_HEAD + '<circle cx="128" cy="128" r="3"/>'
                                                           '<circle cx="400" cy="20" r="3"/></svg>')], "outside"),
        "skeleton bad index": ([blob, "--keypoints", w("k2.svg", SVG_HEAD + '<circle cx="120" cy="128" r="3"/>'
                                                      '<circle cx="140" cy="128" r="3"/></svg>'),
                                "--skeleton", w("s.txt", "0 1\n1 5\n")], "5"),
        "malformed layer json": ([blob, "--keypoints", str(tmp / "k2.svg"), "--layers", w("l.json", "[{oops")],
                                 "l.json: not valid json"),
    }


def test_every_bad_input_is_one_line_exit_2_and_keeps_earlier_outputs(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "rig.json").write_text("EARLIER")
    cases = bad_inputs(tmp_path)
    for name, (args, needle) in cases.items():
        code = main(["prepare", *args, "--out", str(out)])
        err = capsys.readouterr().err
        assert code == 2, name
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("flexiclip: error: "), (name, err)
        assert needle.lower() in lines[0].lower(), (name, lines[0])
        assert "Traceback" not in err
        assert (out / "rig.json").read_text() == "EARLIER", name
        assert sorted(p.name for p in out.iterdir()) == ["rig.json"], name


def test_huge_coordinates_at_the_cli_are_one_line_naming_the_file(tmp_path: Path) -> None:
    # a real process: numpy's overflow RuntimeWarnings go to its stderr, which pytest would capture in-process
    svg = tmp_path / "huge.svg"
    svg.write_text(SVG_HEAD + '<circle cx="128" cy="128" r="60"/><rect x="10" y="10" width="1e308" height="50"/></svg>')
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO / "src"), os.environ.get("PYTHONPATH", "")])}
    code = "import sys; from flexiclip.cli import main; sys.exit(main(sys.argv[1:]))"
    run = subprocess.run([sys.executable, "-c", code, "prepare", str(svg), "--out", str(tmp_path / "out")],
                         capture_output=True, text=True, env=env, timeout=300)
    lines = [ln for ln in run.stderr.splitlines() if ln.strip()]
    assert run.returncode == 2, run.stderr
    assert len(lines) == 1 and lines[0].startswith("flexiclip: error: huge.svg: "), run.stderr
    assert "out of range" in lines[0] and not (tmp_path / "out" / "mesh.npz").exists()
