"""`flexiclip demo`, the README's first command, end to end through `main()`."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image, ImageSequence

from flexiclip.cli import main
from flexiclip.train.config_io import load_config

DEMO_FILES = ["animation.gif", "animation.mp4", "animation.svg", "checkpoint.pt", "config.yaml",
              "contact_sheet.png", "frames", "log.jsonl", "mesh.npz", "meshes.npz", "rest.png", "rig.json",
              "trajectories.json", "trajectories.png"]


def demo(out, frames: int) -> list[str]:
    return ["demo", "--out", str(out), "--steps", "2", "--frames", str(frames), "--size", "32", "--threads", "1"]


def test_demo_writes_the_whole_run_folder_and_loops(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(demo(out, 6)) == 0
    assert "animation.gif" in capsys.readouterr().out
    assert set(DEMO_FILES) <= {p.name for p in out.iterdir()}
    assert len(list((out / "frames").glob("*.png"))) == 6 and len(list((out / "frames").glob("*.svg"))) == 6
    cfg = load_config(out / "config.yaml")
    assert cfg.trajectory.looping and cfg.guidance == "keyframes" and cfg.optim.steps == 2
    # the clip loops without a hold: the 6 frames are one period (frame 6 would be frame 0 again),
    # so the last frame differs from the first, in the meshes, the PNGs and the GIF
    vertices = np.load(out / "meshes.npz")["vertices"]
    assert np.abs(vertices[-1] - vertices[0]).max() > 1e-3
    assert np.abs(vertices[2] - vertices[0]).max() > 1e-3  # (and it moves in between)
    first, last = (np.asarray(Image.open(out / "frames" / f"frame_{i:03d}.png")) for i in (0, 5))
    assert not np.array_equal(last, first)
    with Image.open(out / "animation.gif") as gif:
        shown = [(np.asarray(f.convert("RGB")), f.info["duration"]) for f in ImageSequence.Iterator(gif)]
    assert sum(d for _, d in shown) == pytest.approx(1000 * 6 / cfg.fps, abs=10)
    assert not np.array_equal(shown[-1][0], shown[0][0])

    # the demo again into the same folder replaces the earlier demo as a whole
    assert main(demo(out, 3)) == 0
    assert sorted(p.name for p in (out / "frames").iterdir()) == [f"frame_{i:03d}.{e}" for i in range(3)
                                                                  for e in ("png", "svg")]


def test_demo_refuses_a_folder_holding_another_run(tmp_path, capsys):
    other = tmp_path / "other"
    other.mkdir()
    (other / "config.yaml").write_text("clipart: cat.svg\n")
    capsys.readouterr()
    assert main(demo(other, 3)) == 2
    assert "holds another run" in capsys.readouterr().err
    assert (other / "config.yaml").read_text() == "clipart: cat.svg\n"
