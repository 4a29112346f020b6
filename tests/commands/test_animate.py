"""`flexiclip animate` as people use it: option mapping, the run folder, resume, checkpoints."""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path
from types import SimpleNamespace

import imageio.v3 as iio
import numpy as np
import pytest
import torch
from PIL import Image

from flexiclip.api import RunResult
from flexiclip.cli import main
from flexiclip.commands.animate import add_arguments
from flexiclip.mesh.mesh_io import load_mesh_npz
from flexiclip.motion.arap_motion import bone_length_loss
from flexiclip.rig.rig_json import load_rig_json
from flexiclip.train.animate import animate
from flexiclip.train.checkpoint import load_checkpoint, save_checkpoint
from flexiclip.runs.layout import is_run_output
from flexiclip.train.config import RunConfig
from flexiclip.train.config_io import load_config, save_config
from flexiclip.train.options import OPTIONS, RUN_CONTROL

from tests._support.runs import KEYFRAMES, PIP, animate_argv, snapshot, tiny_config

FRAMES, SIZE, FPS = 5, 32, 7


def animate_args(out: Path, *extra: str, steps: int = 4) -> list[str]:
    """A tiny keyframes run: FRAMES frames at SIZE px, checkpoints every 2 steps."""
    return animate_argv(out, "--guidance", "keyframes", "--keyframes", KEYFRAMES, "--fps", str(FPS),
                        "--checkpoint-every", "2", "--seed", "3", *extra, frames=FRAMES, size=SIZE, steps=steps)


def config_of(argv: list[str]) -> RunConfig:
    """The config ``flexiclip animate`` makes of ``argv`` (``["animate", CLIPART, ...]``)."""
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return RunConfig.from_options(vars(parser.parse_args(argv[1:])))


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    """A finished 4-step run written through ``main``."""
    out = tmp_path_factory.mktemp("cli") / "run"
    assert main(animate_args(out)) == 0
    return out


def test_every_animate_option_lands_in_its_config_field(tmp_path, monkeypatch, capsys):
    captured = {}

    def fake_animate(cfg, **kwargs):
        captured.update(cfg=cfg, **kwargs)
        return RunResult(Path(cfg.out), {}, steps_run=0, stopped=None, final_loss=0.0)

    monkeypatch.setattr("flexiclip.api.animate", fake_animate)
    out = tmp_path / "mapped"
    argv = ["animate", PIP, "--out", str(out), "--prompt", "a cat naps", "--frames", "9", "--fps", "12",
            "--size", "48", "--steps", "17", "--seed", "5", "--guidance", "target", "--model", "tiny-random",
            "--target", "t.gif", "--keyframes", "k.json", "--deformer", "arap", "--posing-iterations", "2",
            "--no-temporal", "--no-flow", "--no-augment", "--lr", "0.03", "--lr-temporal", "0.002",
            "--flow-weight", "1.5", "--guidance-scale", "7.5", "--checkpoint-every", "4", "--hq-scale", "3",
            "--device", "cpu",
            "--keypoints", "kp.svg", "--skeleton", "sk.txt", "--layers", "ly.json", "--rig", "r.json",
            "--auto-rig", "--max-svg-mb", "3.5", "--max-path-commands", "1234", "--no-progress",
            "--threads", "1"]
    assert main(argv) == 0
    cfg = captured["cfg"]
    assert captured == {"cfg": cfg, "replace": False, "resume": False, "progress": False, "early": None}
    assert (cfg.clipart, cfg.prompt, cfg.out) == (PIP, "a cat naps", str(out))
    assert (cfg.frames, cfg.fps, cfg.size, cfg.render.size, cfg.seed) == (9, 12, 48, 48, 5)
    assert (cfg.guidance, cfg.model, cfg.target, cfg.keyframes) == ("target", "tiny-random", "t.gif", "k.json")
    assert (cfg.deformer, cfg.posing_iterations, cfg.device) == ("arap", 2, "cpu")
    assert (cfg.temporal.enabled, cfg.optim.use_flow, cfg.augment.enabled) == (False, False, False)
    assert (cfg.optim.steps, cfg.optim.lr, cfg.optim.lr_temporal, cfg.optim.checkpoint_every) == (17, 0.03, 0.002, 4)
    assert (cfg.sds.guidance_scale, cfg.hq_scale, cfg.optim.flow_weight) == (7.5, 3, 1.5)
    assert (cfg.keypoints, cfg.skeleton, cfg.layers, cfg.rig) == ("kp.svg", "sk.txt", "ly.json", "r.json")
    assert (cfg.auto_rig, cfg.max_svg_mb, cfg.max_path_commands) == (True, 3.5, 1234)
    # config.yaml round-trips the whole tree
    save_config(cfg, tmp_path / "config.yaml")
    assert load_config(tmp_path / "config.yaml") == cfg
    # and without options every field keeps the config's documented default
    defaults = config_of(["animate", PIP, "--out", str(out)])
    assert defaults == RunConfig(clipart=PIP, out=str(out))


def test_every_animate_option_maps_onto_the_config_or_steers_the_run():
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    dests = {a.dest for a in parser._actions} - {"help"}
    assert dests == set(OPTIONS) | set(RUN_CONTROL)


def test_config_yaml_is_what_the_options_said(run):
    expected = config_of(animate_args(run))
    assert load_config(run / "config.yaml") == expected


def test_run_folder_holds_n_frames_of_everything(run):
    traj = json.loads((run / "trajectories.json").read_text())
    keypoints = np.asarray(traj["keypoints"])
    rig = load_rig_json(run / "rig.json", SIZE)
    assert keypoints.shape == (FRAMES, rig.num_keypoints, 2)
    assert traj["fps"] == FPS and traj["size"] == [SIZE, SIZE]
    meshes = np.load(run / "meshes.npz")
    mesh = load_mesh_npz(run / "mesh.npz")
    assert meshes["vertices"].shape == (FRAMES, mesh.num_vertices, 2)
    np.testing.assert_array_equal(meshes["faces"], mesh.faces)
    np.testing.assert_allclose(meshes["rest"], mesh.vertices, atol=1e-6)
    # each keypoint is a mesh vertex: the frames' vertices there are the trajectories
    # (1e-4: the 4-decimal rounding of trajectories.json; the soft handle constraint of the
    # Poisson solve, λ = 1e4, keeps its own error below 1e-5 px at these displacements)
    np.testing.assert_allclose(meshes["vertices"][:, mesh.keypoint_ids], keypoints, atol=1e-4, rtol=0)
    assert np.abs(keypoints - keypoints[0]).max() > 1e-3  # the keypoints did move
    pngs, svgs = sorted((run / "frames").glob("*.png")), sorted((run / "frames").glob("*.svg"))
    assert [p.name for p in pngs] == [f"frame_{i:03d}.png" for i in range(FRAMES)]
    assert [p.name for p in svgs] == [f"frame_{i:03d}.svg" for i in range(FRAMES)]
    with Image.open(run / "animation.gif") as gif:
        assert gif.n_frames == FRAMES and gif.size == (SIZE, SIZE)
    assert iio.imread(run / "animation.mp4", plugin="FFMPEG", index=None).shape[0] == FRAMES
    assert iio.immeta(run / "animation.mp4", plugin="FFMPEG")["fps"] == pytest.approx(FPS)
    # every file the run wrote is one FlexiClip knows it owns (so --overwrite replaces it)
    strangers = [p.name for p in run.iterdir() if not is_run_output(p.name)]
    assert strangers == []


def test_resume_with_more_steps_extends_the_run_to_the_straight_result(run, tmp_path, capsys):
    part = tmp_path / "part"
    assert main(animate_args(part, steps=2)) == 0
    assert main(["metrics", str(part)]) == 0 and (part / "metrics.json").is_file()
    code = main([*animate_args(part, steps=2)[:2], "--out", str(part), "--resume", "--steps", "4", "--no-progress",
                 "--threads", "1"])
    assert code == 0, capsys.readouterr().err
    steps = [json.loads(x)["step"] for x in (part / "log.jsonl").read_text().splitlines()]
    assert steps == [1, 2, 3, 4]
    assert load_config(part / "config.yaml").optim.steps == 4
    assert load_checkpoint(part / "checkpoint.pt")["step"] == 4
    # 2 steps + 2 resumed steps = the uninterrupted 4-step run, bit for bit on CPU
    assert (part / "trajectories.json").read_text() == (run / "trajectories.json").read_text()
    assert not (part / "metrics.json").exists()  # the frames changed: the old metrics went


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("flexiclip: error: ") and "Traceback" not in err, err
    return lines[0]


def resume_args(out: Path) -> list[str]:
    return ["animate", PIP, "--out", str(out), "--resume", "--steps", "6", "--no-progress", "--threads", "1"]


@pytest.mark.parametrize("kind", ["truncated", "garbage", "pickle", "other format"])
def test_corrupt_or_foreign_checkpoint_is_one_line_and_keeps_the_run(run, tmp_path, capsys, kind):
    out = tmp_path / "run"
    shutil.copytree(run, out)
    ckpt = out / "checkpoint.pt"
    if kind == "truncated":
        ckpt.write_bytes(ckpt.read_bytes()[: ckpt.stat().st_size // 2])
    elif kind == "garbage":
        ckpt.write_bytes(b"\x00not a checkpoint\n" * 50)
    elif kind == "pickle":  # a pickle that would run code: weights_only refuses it
        import pickle

        ckpt.write_bytes(pickle.dumps(SimpleNamespace(a=1), protocol=2))
    else:
        torch.save({"format": "someone-else-v3", "weights": torch.zeros(3)}, ckpt)
    before = snapshot(out)
    assert main(resume_args(out)) == 2
    line = one_error_line(capsys)
    assert "checkpoint.pt" in line, line
    assert snapshot(out) == before


def arap_config(out: Path, bone_weight: float) -> RunConfig:
    """ARAP baseline with a lively start (init_scale 1: limbs move ~1 px), 8 steps."""
    cfg = tiny_config(out, size=SIZE, frames=FRAMES, guidance="keyframes", keyframes=KEYFRAMES, deformer="arap")
    cfg.trajectory.init_scale = 1.0
    cfg.optim.steps, cfg.optim.warmup_steps, cfg.optim.bone_weight = 8, 1, bone_weight
    cfg.optim.plateau_patience = 0  # all 8 steps
    cfg.optim.keypoint_weight = 0.0  # the key poses' keypoint term would keep the bones too: isolate the bone term
    return cfg


#: The bone term's weight in the ARAP runs: at 1 its effect on the last step's bones is within
#: what the mesh's density changes (final bone loss 0.60–0.86x the unweighted run's over four
#: meshes of Pip at 64 px); at 10 it is 0.36–0.43x on each of them.
BONE_WEIGHT = 10.0


@pytest.fixture(scope="module")
def arap_runs(tmp_path_factory) -> dict[float, Path]:
    base = tmp_path_factory.mktemp("arap")
    runs = {}
    for weight in (BONE_WEIGHT, 0.0):
        runs[weight] = base / f"bone{weight}"
        animate(arap_config(runs[weight], weight), progress=False)
    return runs


def final_bone_loss(run: Path) -> float:
    keypoints = torch.tensor(json.loads((run / "trajectories.json").read_text())["keypoints"])
    edges = torch.as_tensor(load_rig_json(run / "rig.json", SIZE).edges)
    return float(bone_length_loss(keypoints, edges))


def test_arap_deformer_end_to_end_and_the_bone_loss_falls(arap_runs):
    run = arap_runs[BONE_WEIGHT]
    assert load_config(run / "config.yaml").deformer == "arap"
    assert len(list((run / "frames").glob("*.png"))) == FRAMES and (run / "animation.gif").is_file()
    bone = [json.loads(x)["bone"] for x in (run / "log.jsonl").read_text().splitlines()]
    assert len(bone) == 8 and bone[-1] < 0.5 * max(bone[:2]), bone
    # it is the bone term that keeps the bones: without it they end far more stretched
    assert final_bone_loss(run) < 0.6 * final_bone_loss(arap_runs[0.0])
    # the ARAP handles are soft too: vertices at keypoints within 1e-3 px of the trajectories
    mesh = load_mesh_npz(run / "mesh.npz")
    keypoints = np.asarray(json.loads((run / "trajectories.json").read_text())["keypoints"])
    vertices = np.load(run / "meshes.npz")["vertices"]
    np.testing.assert_allclose(vertices[:, mesh.keypoint_ids], keypoints, atol=1e-3, rtol=0)


def test_checkpoint_of_another_run_is_one_line_and_keeps_the_run(run, arap_runs, tmp_path, capsys):
    out = tmp_path / "run"
    shutil.copytree(run, out)
    shutil.copy(arap_runs[BONE_WEIGHT] / "checkpoint.pt", out / "checkpoint.pt")  # an ARAP run's: other modules
    before = snapshot(out)
    assert main(resume_args(out)) == 2
    line = one_error_line(capsys)
    assert "does not belong to this run" in line, line
    assert snapshot(out) == before


def test_config_yaml_is_written_atomically(tmp_path, monkeypatch):
    path = tmp_path / "config.yaml"
    path.write_text("EARLIER\n")
    real = Path.write_text

    def disk_full(self, text, *args, **kwargs):
        real(self, text[: len(text) // 2], *args, **kwargs)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Path, "write_text", disk_full)
    with pytest.raises(OSError):
        save_config(RunConfig(clipart="x.svg"), path)
    monkeypatch.undo()
    assert path.read_text() == "EARLIER\n"
    assert [p.name for p in tmp_path.iterdir()] == ["config.yaml"]  # no half-written temp left


def test_checkpoint_round_trip_and_format_tag(tmp_path):
    save_checkpoint(tmp_path / "c.pt", {"step": 3, "w": torch.arange(4.0)})
    state = load_checkpoint(tmp_path / "c.pt")
    assert state["step"] == 3 and torch.equal(state["w"], torch.arange(4.0))
