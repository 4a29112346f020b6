"""Which rig a clipart gets and where it came from: ``Rig.origin`` and the one line
``flexiclip prepare`` / ``animate`` print (:func:`flexiclip.rig.rig.rig_line`)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from flexiclip.cli import main
from flexiclip.clipart.load import load
from flexiclip.examples import example_path
from flexiclip.rig.rig import rig_line

from tests._support.cliparts import BUNDLED, write_aniclipart_copy
from tests._support.runs import animate_argv


@pytest.fixture(scope="module")
def aniclipart(tmp_path_factory) -> Path:
    """Pip in AniClipart's files (``pip_scaled.svg``, keypoint SVGs, skeleton TXT)."""
    return write_aniclipart_copy(BUNDLED["pip"], tmp_path_factory.mktemp("ani") / "pip")


def test_origin_names_the_files_and_how_they_were_found(aniclipart: Path, tmp_path: Path) -> None:
    found = load(aniclipart, size=64).rig
    assert rig_line(found) == (f"rig: {found.num_keypoints} keypoints from pip_keypoint_scaled.svg + "
                               "pip_skeleton.txt (AniClipart files found beside the clipart)")
    alone = tmp_path / "alone.svg"
    shutil.copyfile(aniclipart, alone)
    auto = load(alone, size=64).rig
    assert rig_line(auto) == f"rig: automatic ({auto.num_keypoints} keypoints from the silhouette)"
    given = load(alone, size=64, keypoints=aniclipart.with_name("pip_keypoint.svg"),
                 skeleton=aniclipart.with_name("pip_skeleton.txt")).rig
    assert rig_line(given) == (f"rig: {given.num_keypoints} keypoints from pip_keypoint.svg + pip_skeleton.txt "
                               "(AniClipart files)")
    bare = load(alone, size=64, keypoints=aniclipart.with_name("pip_keypoint.svg")).rig
    assert rig_line(bare).endswith("(AniClipart files); bones: minimum spanning tree")
    rig = load(alone, size=64, rig=example_path("pip_rig.json")).rig
    assert rig_line(rig) == f"rig: {rig.num_keypoints} keypoints from pip_rig.json (--rig FILE)"


def test_prepare_prints_the_rig_line(aniclipart: Path, tmp_path: Path, capsys) -> None:
    assert main(["prepare", str(aniclipart), "--out", str(tmp_path / "a"), "--size", "64"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln for ln in lines if ln.startswith("rig: ")] == [rig_line(load(aniclipart, size=64).rig)]
    assert main(["prepare", str(aniclipart), "--out", str(tmp_path / "b"), "--size", "64", "--auto-rig"]) == 0
    assert "rig: automatic (" in capsys.readouterr().out


def test_animate_prints_the_rig_line_of_the_run(aniclipart: Path, tmp_path: Path, capsys) -> None:
    argv = animate_argv(tmp_path / "run", "--guidance", "keyframes", "--motion", "wave", frames=3, size=48, steps=1)
    argv[1] = str(aniclipart)
    assert main([*argv, "--no-progress"]) == 0
    out = capsys.readouterr().out
    rigs = [ln for ln in out.splitlines() if ln.startswith("rig: ")]
    assert len(rigs) == 1 and "from pip_keypoint_scaled.svg + pip_skeleton.txt (AniClipart files" in rigs[0], out
