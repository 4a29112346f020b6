"""The clipart and mesh built in the helper process are the run's own, or not used at all."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from flexiclip.cli import build_parser
from flexiclip.errors import InputError
from flexiclip.examples import example_path
from flexiclip.helper_process import ENV
from flexiclip.mesh.build_mesh import build_mesh
from flexiclip.train.config import RunConfig
from flexiclip.train.early_build import ClipartSpec, EarlyBuild
from tests._support.runs import assert_same_run_files

forks = pytest.mark.skipif(not sys.platform.startswith("linux") or (os.cpu_count() or 1) < 2,
                           reason="the helper forks, on Linux with two cores or more")


def animate_options(*argv: str) -> dict:
    args = build_parser().parse_args(["animate", *argv])
    options = vars(args)
    options.pop("command"), options.pop("verbose")
    return options


@pytest.mark.parametrize("argv", [
    (),
    ("--size", "128", "--auto-rig"),
    ("--rig", "r.json", "--max-svg-mb", "5", "--max-path-commands", "900", "--frames", "8"),
    ("--keypoints", "k.txt", "--skeleton", "s.txt", "--layers", "l.json", "--motion", "wave"),
])
def test_the_spec_of_the_options_is_the_configs(argv) -> None:
    options = animate_options("pip.svg", "--out", "run", *argv)
    assert ClipartSpec.from_options(options) == RunConfig.from_options(options).clipart_spec()
    assert ClipartSpec.from_options(options) != RunConfig.from_options({**options, "size": 200}).clipart_spec()


@forks
def test_take_gives_the_clipart_and_mesh_of_the_spec_once(monkeypatch) -> None:
    monkeypatch.delenv(ENV, raising=False)
    options = animate_options(str(example_path("pip.svg")), "--out", "run", "--size", "128")
    early = EarlyBuild.start(options)
    assert early is not None
    try:
        spec = RunConfig.from_options(options).clipart_spec()
        assert early.take(RunConfig.from_options({**options, "size": 96}).clipart_spec()) is None  # another spec
        early2 = EarlyBuild.start(options)
        assert early2 is not None
        try:
            clipart, mesh = early2.take(spec)
            assert early2.take(spec) is None  # once
        finally:
            early2.close()
    finally:
        early.close()
    here = spec.load()
    assert np.array_equal(clipart.textures, here.textures)
    assert np.array_equal(clipart.rig.keypoints, here.rig.keypoints)
    local = build_mesh(here, spec.mesh)
    assert np.array_equal(mesh.vertices, local.vertices) and np.array_equal(mesh.faces, local.faces)
    assert np.array_equal(mesh.point_face, local.point_face)


@forks
def test_a_bad_clipart_fails_where_the_run_would(tmp_path, monkeypatch) -> None:
    monkeypatch.delenv(ENV, raising=False)
    options = animate_options(str(tmp_path / "missing.svg"), "--out", "run")
    early = EarlyBuild.start(options)
    assert early is not None
    spec = RunConfig.from_options(options).clipart_spec()
    with pytest.raises(InputError) as here:
        spec.load()
    try:
        with pytest.raises(InputError) as there:
            early.take(spec)
    finally:
        early.close()
    assert str(there.value) == str(here.value)


def _console(*argv: str, helper: str) -> subprocess.CompletedProcess[str]:
    code = "import sys\nfrom flexiclip.cli import main\nsys.exit(main())\n"
    return subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=600,
                          env={**os.environ, ENV: helper})


@forks
@pytest.mark.slow
def test_the_console_script_writes_the_same_run_with_and_without_the_helper(tmp_path) -> None:
    runs = {}
    for helper in ("1", "0"):
        out = tmp_path / f"helper{helper}"
        done = _console("-v", "animate", str(example_path("pip.svg")), "--motion", "wave", "--frames", "6",
                        "--size", "96", "--steps", "3", "--threads", "1", "--no-progress", "--out", str(out),
                        helper=helper)
        assert done.returncode == 0, done.stderr
        used = ("clipart and mesh built in the helper process" in done.stderr,
                "writes the PNG frames, GIF and WebP" in done.stderr)
        assert used == ((True, True) if helper == "1" else (False, False)), done.stderr
        runs[helper] = out
    names = assert_same_run_files(runs["0"], runs["1"])
    assert len([n for n in names if n.endswith(".png") and n.startswith("frames/")]) == 6
    bad = _console("animate", str(tmp_path / "missing.svg"), "--motion", "wave", "--out", str(tmp_path / "bad"),
                   helper="1")
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert bad.stderr.strip().splitlines() == [f"flexiclip: error: file not found: {tmp_path / 'missing.svg'}"]


#: The meshing code (Triangle, shapely, scipy's k-d trees): the helper builds the mesh, so the
#: console script's own process never imports it (about 0.2 s of every command).
MESHING = ("flexiclip.mesh.build_mesh", "flexiclip.mesh.triangulate_polygons", "shapely", "triangle",
           "scipy.spatial")


@forks
def test_the_console_script_handed_its_mesh_imports_no_meshing_code(tmp_path) -> None:
    code = ("import json, sys\nfrom flexiclip.cli import run_command\n"
            "status = run_command(sys.argv[1:], preload=True)\n"
            f"print(json.dumps([status] + [m for m in {MESHING!r} if m in sys.modules]))\n")
    argv = ["-v", "animate", str(example_path("pip.svg")), "--guidance", "keyframes", "--keyframes",
            str(example_path("pip_cheer_keyframes.json")), "--frames", "4", "--size", "64", "--steps", "2",
            "--threads", "1", "--no-progress", "--out", str(tmp_path / "run")]
    done = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=600,
                          env={**os.environ, ENV: "1"})
    assert done.returncode == 0, done.stderr
    assert "clipart and mesh built in the helper process" in done.stderr
    status, *imported = json.loads(done.stdout.strip().splitlines()[-1])
    assert status == 0 and (tmp_path / "run" / "animation.gif").exists()
    assert imported == []
