"""Body labels in rig.json (read, write, validate) and in ``flexiclip prepare``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from flexiclip.cli import main
from flexiclip.errors import InputError
from flexiclip.rig.body import BodyPart
from flexiclip.rig.body_labels import body_of, label_rig
from flexiclip.rig.rig import Rig
from flexiclip.rig.rig_json import load_rig_json, save_rig_json

from tests._support.cliparts import BUNDLED

KP = np.array([[50.0, 20.0], [50.0, 50.0], [30.0, 80.0], [70.0, 80.0]])
EDGES = np.array([[0, 1], [1, 2], [1, 3]])
PARTS = [BodyPart("head", None, (0,), (1,)), BodyPart("leg", "right", (2,), (1,)), BodyPart("leg", "left", (3,), (1,))]


def _write(tmp_path: Path, **extra: object) -> Path:
    data = {"format": "flexiclip-rig", "version": 1, "size": 100, "keypoints": KP.tolist(), "edges": EDGES.tolist()}
    data.update(extra)
    path = tmp_path / "rig.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def test_labels_round_trip_through_rig_json(tmp_path: Path) -> None:
    rig = Rig(KP, EDGES, names=["head", "hips", None, "left_foot"], parts=list(PARTS), labels_uncertain="a guess")
    save_rig_json(rig, tmp_path / "rig.json", 100)
    back = load_rig_json(tmp_path / "rig.json", 100)
    assert back.names == rig.names and back.parts == rig.parts and back.labels_uncertain == "a guess"
    body = body_of(back)
    assert body.source == "rig" and not body.confident and body.reason == "a guess"


def test_a_rig_without_labels_writes_the_old_format(tmp_path: Path) -> None:
    save_rig_json(Rig(KP, EDGES), tmp_path / "rig.json", 100)
    data = json.loads((tmp_path / "rig.json").read_text(encoding="utf-8"))
    assert set(data) == {"format", "version", "size", "keypoints", "edges", "layers"} and data["version"] == 1
    back = load_rig_json(tmp_path / "rig.json", 100)
    assert back.names is None and back.parts is None and back.labels_uncertain is None


def test_user_labels_win_and_a_part_without_base_hangs_from_its_skeleton_neighbour(tmp_path: Path) -> None:
    path = _write(tmp_path, parts=[{"label": "head", "side": None, "chain": [0]},
                                   {"label": "tentacle", "side": "left", "chain": [3]}])
    rig = load_rig_json(path, 100)
    assert rig.parts == [BodyPart("head", None, (0,), (1,)), BodyPart("tentacle", "left", (3,), (1,))]
    body = body_of(rig)
    assert body.source == "rig" and body.confident and body.part("tentacle", "left") is not None


@pytest.mark.parametrize("extra,words", [
    ({"parts": [{"label": "hand", "side": None, "chain": [2]}]}, "label 'hand' is not one of"),
    ({"parts": [{"label": "arm", "side": "up", "chain": [2]}]}, "side must be"),
    ({"parts": [{"label": "arm", "side": None, "chain": [9]}]}, "index 9 is out of range"),
    ({"parts": [{"label": "arm", "side": None, "chain": []}]}, "'chain' must be a list"),
    ({"parts": [{"label": "arm", "side": None, "chain": [2, 2]}]}, "repeats a keypoint"),
    ({"parts": {"label": "arm"}}, "'parts' must be a list"),
    ({"names": ["a", "b"]}, "'names' has 2 entries for 4 keypoints"),
    ({"names": ["a", 1, None, None]}, "'names' must be a list of strings"),
    ({"labels_uncertain": 3}, "'labels_uncertain' must be a string"),
])
def test_bad_labels_are_one_line_errors_naming_the_file(tmp_path: Path, extra: dict, words: str) -> None:
    with pytest.raises(InputError) as err:
        load_rig_json(_write(tmp_path, **extra), 100)
    message = str(err.value)
    assert message.startswith("rig.json: ") and words in message and "\n" not in message


def test_label_rig_keeps_the_rig_and_adds_the_labels() -> None:
    rig = Rig(KP, EDGES, source="auto")
    body = body_of(rig)
    labelled = label_rig(rig, body)
    assert labelled.source == "auto" and np.array_equal(labelled.keypoints, KP)
    assert labelled.parts == list(body.parts) and rig.parts is None


def test_prepare_prints_the_labels_and_writes_them_into_rig_json(tmp_path: Path, capsys) -> None:
    out = tmp_path / "prep"
    assert main(["prepare", str(BUNDLED["pip"].svg), "--out", str(out), "--size", "128"]) == 0
    printed = capsys.readouterr().out
    assert "body: human, front view, upright" in printed
    assert "  left arm: keypoints 3 5 7 from 1" in printed and "  head: keypoints 0 from 1" in printed
    data = json.loads((out / "rig.json").read_text(encoding="utf-8"))
    assert data["names"][0] == "head" and {"label": "head", "side": None, "chain": [0], "base": [1]} in data["parts"]
    # a user's fix in rig.json is what the next prepare uses
    data["parts"] = [p for p in data["parts"] if p["label"] != "head"] + [
        {"label": "ear", "side": None, "chain": [0], "base": [1]}]
    fixed = tmp_path / "fixed_rig.json"
    fixed.write_text(json.dumps(data), encoding="utf-8")
    assert main(["prepare", str(BUNDLED["pip"].svg), "--rig", str(fixed), "--out", str(tmp_path / "again"),
                 "--size", "128"]) == 0
    printed = capsys.readouterr().out
    assert "(labels: rig)" in printed and "  ear: keypoints 0 from 1" in printed and "  head:" not in printed


def test_prepare_says_when_the_labels_are_uncertain(tmp_path: Path, capsys) -> None:
    assert main(["prepare", str(BUNDLED["teacup"].svg), "--out", str(tmp_path / "cup"), "--size", "128"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if "labels uncertain:" in ln]
    assert len(lines) == 1
    data = json.loads((tmp_path / "cup" / "rig.json").read_text(encoding="utf-8"))
    assert data["labels_uncertain"] == lines[0].split("labels uncertain: ", 1)[1]
