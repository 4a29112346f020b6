"""Sprite sheets: the TexturePacker JSON loads, each frame cut from the atlas is its PNG frame exactly."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
from PIL import Image

from flexiclip.cli import main
from flexiclip.runs.read import frame_paths


def test_spritesheet_frames_cut_from_the_atlas_are_the_png_frames(pip_run: Path, tmp_path: Path, capsys) -> None:
    run = tmp_path / "run"
    shutil.copytree(pip_run, run)
    assert main(["export", str(run), "--spritesheet", "--threads", "1"]) == 0
    assert "wrote spritesheet" in capsys.readouterr().out
    doc = json.loads((run / "animation_sheet.json").read_text(encoding="utf-8"))
    assert doc["meta"]["image"] == "animation_sheet.png"
    with Image.open(run / doc["meta"]["image"]) as im:
        assert im.mode == "RGBA" and im.size == (doc["meta"]["size"]["w"], doc["meta"]["size"]["h"])
        atlas = np.asarray(im)
    pngs = frame_paths(run)
    names = doc["animations"]["default"]
    assert len(names) == len(pngs) == len(doc["frames"])
    for name, path in zip(names, pngs):
        r = doc["frames"][name]["frame"]
        with Image.open(path) as im:
            np.testing.assert_array_equal(atlas[r["y"]:r["y"] + r["h"], r["x"]:r["x"] + r["w"]],
                                          np.asarray(im.convert("RGBA")))
    assert sum(f["duration"] for f in doc["frames"].values()) == 100 * len(pngs)  # 10 fps: one loop in N/10 s
    # the Godot resource names one region per frame, the same rectangles, in one looping animation
    tres = (run / "animation_sheet.tres").read_text(encoding="utf-8")
    assert tres.startswith('[gd_resource type="SpriteFrames"') and 'path="res://animation_sheet.png"' in tres
    regions = [tuple(map(int, m)) for m in re.findall(r"region = Rect2\((\d+), (\d+), (\d+), (\d+)\)", tres)]
    assert regions == [(doc["frames"][n]["frame"]["x"], doc["frames"][n]["frame"]["y"], doc["frames"][n]["frame"]["w"],
                        doc["frames"][n]["frame"]["h"]) for n in names]
    assert '"loop": true' in tres and '"speed": 10.0' in tres
