"""Run folders carry ``animation.json``; ``flexiclip export`` rebuilds exports without optimising."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from flexiclip.cli import main
from flexiclip.runs.read import read_frames

from tests._support.lottie_tools import rlottie_frames, schema_errors
from tests._support.runs import PIP
from tests._support.runs import PIP_RUN_FRAMES as FRAMES
from tests._support.runs import PIP_RUN_SIZE as SIZE


@pytest.fixture(scope="module")
def run_dir(pip_run: Path) -> Path:
    """The shared Pip run (``pip_run``, sway): these tests only read it, or change copies of it."""
    return pip_run


def test_every_run_folder_has_a_valid_lottie_matching_its_frames(run_dir: Path) -> None:
    text = (run_dir / "animation.json").read_text(encoding="utf-8")
    doc = json.loads(text)
    assert schema_errors(doc) == []
    assert (doc["fr"], doc["ip"], doc["op"], doc["w"]) == (10.0, 0, FRAMES, SIZE)
    frames = read_frames(run_dir).astype(np.float64) / 255.0
    vertices = np.load(run_dir / "meshes.npz")["vertices"]
    mid = int(np.abs(vertices - vertices[0]).max(axis=(1, 2)).argmax())  # the frame farthest from rest
    assert np.abs(vertices[mid] - vertices[0]).max() > 1.0  # the clip moves, so the check means something
    got = rlottie_frames(text, [0, mid], SIZE)
    for j, k in enumerate((0, mid)):
        err = np.abs(got[j] - frames[k]).mean() * 255
        assert err <= 4.0, (k, err)


def test_export_rebuilds_each_kind_from_the_run(run_dir: Path, tmp_path: Path, capsys) -> None:
    run = tmp_path / "copy"
    shutil.copytree(run_dir, run)
    before = {name: (run / name).read_bytes() for name in ("animation.json", "animation.svg")}
    for name in ("animation.json", "animation.svg", "animation.gif", "animation.mp4"):
        (run / name).unlink()
    assert main(["export", str(run), "--lottie"]) == 0
    assert (run / "animation.json").read_bytes() == before["animation.json"]  # same file as the run wrote
    assert not (run / "animation.svg").exists() and not (run / "animation.gif").exists()
    assert main(["export", str(run)]) == 0  # no flag: everything
    out = capsys.readouterr().out
    for kind in ("lottie", "svg", "gif", "mp4", "webp"):
        assert f"wrote {kind}:" in out
    assert (run / "animation.svg").read_bytes() == before["animation.svg"]
    assert (run / "animation.gif").stat().st_size > 0 and (run / "animation.mp4").stat().st_size > 0
    png = read_frames(run)
    np.testing.assert_array_equal(png, read_frames(run_dir))  # re-rendered frames are the run's frames
    leftovers = [p.name for p in run.rglob(".*tmp-*")]
    assert leftovers == []


def test_export_errors_are_one_line(run_dir: Path, tmp_path: Path, capsys) -> None:
    not_run = tmp_path / "plain"
    not_run.mkdir()
    moved = tmp_path / "moved"
    shutil.copytree(run_dir, moved)
    cfg = (moved / "config.yaml").read_text(encoding="utf-8")
    (moved / "config.yaml").write_text(cfg.replace(PIP, str(tmp_path / "gone.svg")),
                                       encoding="utf-8")
    broken = tmp_path / "broken"
    shutil.copytree(run_dir, broken)
    (broken / "meshes.npz").write_bytes(b"not a zip")
    cases = [(not_run, "not a FlexiClip run folder"), (tmp_path / "missing", "not a FlexiClip run folder"),
             (moved, "--clipart"), (broken, "meshes.npz")]
    for folder, needle in cases:
        assert main(["export", str(folder)]) == 2
        err = capsys.readouterr().err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("flexiclip: error:") and needle in lines[0], err
    assert not (not_run / "animation.json").exists()
    # --clipart points a moved run at its clipart
    (moved / "animation.json").unlink()
    assert main(["export", str(moved), "--lottie", "--clipart", PIP]) == 0
    assert (moved / "animation.json").read_bytes() == (run_dir / "animation.json").read_bytes()
