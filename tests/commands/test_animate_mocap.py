"""`flexiclip animate --motion FILE` end to end, malformed motion files, and the offline prompt."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from flexiclip.cli import main
from flexiclip.clipart.load import load
from flexiclip.mocap.accuracy import follow_error
from flexiclip.mocap.clip import sample_clip
from flexiclip.mocap.load import load_clip
from flexiclip.rig.body_labels import body_of

from tests._support.cliparts import SHARED_CLIPARTS
from tests._support.mocap import arm_swing_poses, frontal_points, write_bvh, write_coco, write_openpose
from tests._support.runs import PIP, animate_argv

FRAMES, SIZE = 8, 64
HUMAN = SHARED_CLIPARTS / "woman_wave" / "woman_wave_scaled.svg"


def run_follow_error(out: Path, clipart: Path, motion: Path, **load_kw):
    """The acceptance metric of a finished run: its keypoints against the clip at the run's frames."""
    traj = json.loads((out / "trajectories.json").read_text())
    kp = np.asarray(traj["keypoints"], dtype=np.float64) * SIZE / traj["size"][0]
    c = load(clipart, size=SIZE, **load_kw)
    body = body_of(c.rig, mask=c.alpha > 0.5, size=c.size)
    return follow_error(kp, c.rig.keypoints, body, sample_clip(load_clip(motion), kp.shape[0]))


def test_pip_follows_a_generated_bvh(tmp_path, capsys):
    motion = write_bvh(tmp_path / "swing.bvh", arm_swing_poses(20), family="cmu", order="XYZ")
    out = tmp_path / "run"
    assert main(animate_argv(out, "--motion", str(motion), frames=FRAMES, size=SIZE, steps=3)) == 0
    keys = json.loads((out / "keyframes.json").read_text())
    assert len(keys["keyframes"]) == FRAMES
    doc = json.loads((out / "retarget.json").read_text())
    assert doc["format"] == "flexiclip-retarget" and doc["clip"]["family"] == "cmu"
    assert {b["part"] for b in doc["bones"]} >= {"left arm", "right arm", "left leg", "right leg"}
    err = run_follow_error(out, Path(PIP), motion)
    assert err.bones >= 8 and err.error < 10.0 and err.error <= 0.4 * err.still, err
    assert (out / "contact_sheet.png").is_file() and (out / "animation.gif").is_file()


@pytest.mark.skipif(not HUMAN.is_file(), reason="needs the AniClipart samples in ../shared/cliparts")
@pytest.mark.parametrize("kind", ["openpose", "coco"])
def test_an_aniclipart_human_follows_a_frontal_pose_file(tmp_path, kind):
    clip3d = load_clip(write_bvh(tmp_path / "swing.bvh", arm_swing_poses(16)))
    if kind == "openpose":
        motion = write_openpose(tmp_path / "op", frontal_points(clip3d, "body_25"))
    else:
        motion = write_coco(tmp_path / "coco.json", frontal_points(clip3d, "coco_17"))
    out = tmp_path / "run"
    argv = animate_argv(out, "--motion", str(motion), frames=FRAMES, size=SIZE, steps=3)
    argv[1] = str(HUMAN)
    assert main(argv) == 0
    assert json.loads((out / "retarget.json").read_text())["clip"]["source"] == kind
    err = run_follow_error(out, HUMAN, motion)
    assert err.bones == 8 and err.error < 10.0 and err.error <= 0.4 * err.still, err


GOOD = arm_swing_poses(3)


def malformed(tmp_path: Path, kind: str) -> Path:
    from flexiclip.mocap.synth import bvh_text

    text = bvh_text(GOOD)
    head, rows = text.split("Frame Time:")[0], text.split("\n")
    if kind == "truncated":
        text = text[: len(text) // 3]
    elif kind == "nan":
        text = text.replace(rows[-2], rows[-2].replace(rows[-2].split()[4], "nan", 1))
    elif kind == "zero frames":
        text = head.replace("Frames: 3", "Frames: 0") + "Frame Time: 0.033\n"
    elif kind == "million frames":
        text = text.replace("Frames: 3", "Frames: 1000000")
    elif kind == "value count":
        text = text.replace(rows[-2], rows[-2] + " 0.0")
    path = tmp_path / f"{kind.replace(' ', '_')}.bvh"
    path.write_text(text)
    return path


@pytest.mark.parametrize("kind", ["truncated", "nan", "zero frames", "million frames", "value count"])
def test_malformed_motion_files_give_one_line_and_exit_2(tmp_path, capsys, kind):
    out = tmp_path / "run"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(animate_argv(out, "--motion", str(malformed(tmp_path, kind)), frames=5, size=32, steps=1)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("flexiclip: error: "), err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


@pytest.mark.parametrize("extra, message", [
    (["--motion", "moonwalk"], "unknown motion 'moonwalk'"),
    (["--motion", "punch", "--motion-range", "3:1"], "--motion-range"),
    (["--motion", "punch", "--motion-range", "0:99"], "outside the clip"),
    (["--motion", "wave", "--motion-range", "0:1"], "apply to a motion file"),
    (["--motion", "punch", "--part", "left arm"], "--part"),
])
def test_bad_motion_options(tmp_path, capsys, extra, message):
    assert main(animate_argv(tmp_path / "run", *extra, frames=5, size=32, steps=1)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


@pytest.mark.parametrize("prompt, motion", [("Pip is waving hello", "wave"), ("the boxer is punching", "punch")])
def test_the_offline_prompt_picks_a_motion_without_touching_the_hub(tmp_path, capsys, monkeypatch, prompt, motion):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    import huggingface_hub

    def no_hub(*args, **kwargs):
        raise AssertionError("the hub was touched")

    monkeypatch.setattr(huggingface_hub, "hf_hub_download", no_hub)
    monkeypatch.setattr(huggingface_hub, "snapshot_download", no_hub)
    out = tmp_path / "run"
    assert main(animate_argv(out, "--prompt", prompt, frames=5, size=32, steps=1)) == 0
    err = capsys.readouterr().err
    notes = [ln for ln in err.splitlines() if "picks --motion" in ln]
    assert len(notes) == 1 and f"--motion {motion}" in notes[0] and "--motion NAME|FILE" in notes[0]
    assert "huggingface" not in err.lower()
    assert "motion: " + motion in (out / "config.yaml").read_text()


def test_motions_lists_builtins_and_clips(capsys):
    assert main(["motions"]) == 0
    lines = capsys.readouterr().out.splitlines()
    names = [ln.split()[0] for ln in lines]
    assert {"wave", "walk", "punch", "jumping_jack", "wave_hello"} <= set(names)
    assert any("mocap clip" in ln for ln in lines)


def test_an_edited_retarget_json_drives_the_next_run(tmp_path):
    motion = write_bvh(tmp_path / "swing.bvh", arm_swing_poses(10))
    first, second = tmp_path / "first", tmp_path / "second"
    assert main(animate_argv(first, "--motion", str(motion), frames=5, size=32, steps=1)) == 0
    doc = json.loads((first / "retarget.json").read_text())
    for bone in doc["bones"]:
        if bone["part"] == "left arm":
            bone["clip"] = None  # leave the left arm as drawn
    (tmp_path / "edited.yaml").write_text(json.dumps(doc))  # JSON is YAML too
    argv = animate_argv(second, "--motion", str(motion), "--retarget", str(tmp_path / "edited.yaml"), frames=5,
                        size=32, steps=1)
    assert main(argv) == 0
    keys = lambda run: np.array([k["keypoints"] for k in json.loads((run / "keyframes.json").read_text())["keyframes"]])  # noqa: E731
    def arm_angles(run: Path) -> np.ndarray:  # Pip's neck -> left shoulder -> elbow -> wrist
        v = np.diff(keys(run)[:, [1, 3, 5, 7]], axis=1)
        return np.degrees(np.arctan2(v[..., 1], v[..., 0]))

    assert np.ptp(arm_angles(first), axis=0).max() > 10.0
    np.testing.assert_allclose(np.ptp(arm_angles(second), axis=0), 0.0, atol=1e-6)  # as drawn, all along
    assert "left arm" not in {b["part"] for b in json.loads((second / "retarget.json").read_text())["bones"]}
