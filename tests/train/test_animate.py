"""`flexiclip animate` end to end: motion recovery, tiny SDS prior, resume, bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch
from PIL import Image

from flexiclip.cli import main
from flexiclip.examples import example_path
from flexiclip.errors import FlexiClipError
from flexiclip.train.animate import animate
from flexiclip.train.components import build_components
from flexiclip.train.config import RunConfig
from flexiclip.train.trainer import Trainer

from tests._support.cliparts import BUNDLED
from tests._support.runs import animate_killed_at_step, tiny_config


def small_config(tmp_path, clipart, size=64, frames=8, **kw) -> RunConfig:
    # a coarse mesh: a few hundred faces
    return tiny_config(tmp_path / "run", clipart=clipart, size=size, frames=frames, face_area=0.0025,
                       prompt="a boy waves", **kw)


def rotation_angles(cfg: RunConfig, degrees: float = 10.0) -> torch.Tensor:
    """``(N,)`` radians of the target rotation: a ±degrees sine over the clip."""
    return torch.sin(torch.linspace(0, 2 * math.pi, cfg.frames)) * math.radians(degrees)


def rotation_about(rest: np.ndarray, moved: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Least-squares rotation angle (radians) about ``centre`` taking ``(M, 2)`` rest points
    to each frame of ``(N, M, 2)`` moved points (y down, the renderer's convention)."""
    a, b = rest - centre, moved - centre
    cross = (a[None, :, 0] * b[..., 1] - a[None, :, 1] * b[..., 0]).sum(-1)
    dot = (a[None] * b).sum((-2, -1))
    return np.arctan2(cross, dot)


def rotated_target(cfg: RunConfig, folder, degrees: float = 10.0) -> np.ndarray:
    """Render the clipart rotated ±degrees about its base over the clip; write PNG frames."""
    cfg_t = RunConfig(**{**cfg.__dict__, "guidance": "keyframes", "keyframes": str(example_path(
        "pip_cheer_keyframes.json"))})
    comps = build_components(cfg_t)
    rest = torch.as_tensor(comps.mesh.vertices, dtype=torch.float32)
    base = torch.tensor([rest[:, 0].mean().item(), rest[:, 1].max().item()])
    angles = rotation_angles(cfg, degrees)
    c, s = torch.cos(angles), torch.sin(angles)
    rot = torch.stack([torch.stack([c, -s], -1), torch.stack([s, c], -1)], -2)  # (N,2,2)
    verts = (rest - base) @ rot.transpose(1, 2) + base
    with torch.no_grad():
        frames = comps.renderer(verts).rgb
    folder.mkdir()
    arr = (frames.permute(0, 2, 3, 1).numpy() * 255 + 0.5).astype(np.uint8)
    for i, f in enumerate(arr):
        Image.fromarray(f).save(folder / f"frame_{i:03d}.png")
    static = comps.renderer(rest[None].expand(cfg.frames, -1, -1)).rgb
    return arr.astype(np.float64), (static.permute(0, 2, 3, 1).detach().numpy() * 255).astype(np.float64)


def read_frames(run) -> np.ndarray:
    from flexiclip.runs.read import read_rgb  # the RGBA frames composited on white

    files = sorted((run / "frames").glob("frame_*.png"))
    return np.stack([read_rgb(f).astype(np.float64) for f in files])


def test_target_guidance_recovers_a_rotation(tmp_path):
    clip = BUNDLED["girl"].svg
    cfg = small_config(tmp_path, clip, size=64, frames=24, guidance="target")
    target, static = rotated_target(cfg, tmp_path / "target")
    cfg.target = str(tmp_path / "target")
    cfg.optim.steps, cfg.optim.warmup_steps, cfg.optim.lr = 80, 10, 0.02  # a short run takes longer steps
    # all 80 steps: where the plateau rule stops the run (step 56 or later, its loss still
    # falling) turned on rounding, so the result depended on the checkout's path
    cfg.optim.plateau_patience = 0
    cfg.trajectory.segments = 2  # one cubic per half period of the sine
    animate(cfg, progress=False)
    got = read_frames(tmp_path / "run")
    err_static = np.abs(static - target).mean()
    err = np.abs(got - target).mean()
    assert err <= 0.33 * err_static, (err, err_static)
    # the motion itself: the ±10° sine, read back from the keypoints the run wrote
    traj = json.loads((tmp_path / "run" / "trajectories.json").read_text())
    keypoints = np.asarray(traj["keypoints"])
    rest = np.load(tmp_path / "run" / "meshes.npz")["rest"]
    base = np.array([rest[:, 0].mean(), rest[:, 1].max()])
    got_deg = np.degrees(rotation_about(keypoints[0], keypoints, base))
    want_deg = np.degrees(rotation_angles(cfg).numpy())
    off = got_deg - want_deg
    # (measured: 0.28° RMS, 0.52° at worst; one cubic for the whole period could not do it:
    # its best least-squares fit of 10°·sin is already 1.6° off at its worst frame)
    assert np.abs(off).max() <= 2.0, np.round(off, 2)


def test_tiny_sds_with_flow_gives_every_parameter_a_finite_gradient(tmp_path):
    cfg = small_config(tmp_path, example_path("pip.svg"), guidance="sds", model="tiny-random")
    cfg.optim.steps = 3
    comps = build_components(cfg)
    trainer = Trainer(cfg, comps, tmp_path)
    records = [trainer.train_step() for _ in range(3)]
    assert all(math.isfinite(r["total"]) and "flow_score" in r and "flow_jacobian" in r for r in records)
    named = dict(comps.motion.named_parameters())
    assert any(n.startswith("temporal.") for n in named)
    for name, p in named.items():
        assert p.grad is not None and torch.isfinite(p.grad).all(), name
        assert p.grad.abs().sum() > 0, name
    run = tmp_path / "run2"
    cfg.out = str(run)
    animate(cfg, progress=False)
    for name in ("animation.gif", "animation.mp4", "animation.svg", "trajectories.json", "meshes.npz",
                 "config.yaml", "log.jsonl", "checkpoint.pt", "contact_sheet.png", "frames/frame_007.png",
                 "frames/frame_007.svg"):
        assert (run / name).is_file(), name
    assert len((run / "log.jsonl").read_text().splitlines()) == 3


def keyframes_config(tmp_path, name="run"):
    cfg = small_config(tmp_path, example_path("pip.svg"), guidance="keyframes",
                       keyframes=str(example_path("pip_cheer_keyframes.json")))
    cfg.out = str(tmp_path / name)
    cfg.optim.checkpoint_every = 3
    return cfg


def test_resume_after_a_crash_gives_the_uninterrupted_result(tmp_path, monkeypatch):
    full = keyframes_config(tmp_path, "full")
    full.optim.steps = 7
    animate(full, progress=False)
    expected = json.loads((tmp_path / "full" / "trajectories.json").read_text())["keypoints"]

    part = keyframes_config(tmp_path, "part")
    part.optim.steps = 7
    animate_killed_at_step(part, monkeypatch, 5)  # dies after the checkpoint at step 3, before the one at 6
    result = animate(part, resume=True, progress=False)
    assert result.steps_done == 7
    got = json.loads((tmp_path / "part" / "trajectories.json").read_text())["keypoints"]
    assert got == expected  # bit-identical on CPU (rounded to 1e-4 px in the file)
    steps = [json.loads(x)["step"] for x in (tmp_path / "part" / "log.jsonl").read_text().splitlines()]
    assert steps == list(range(1, 8))


def test_nan_stops_with_a_clear_error_and_keeps_the_checkpoint(tmp_path, monkeypatch):
    cfg = keyframes_config(tmp_path)
    cfg.optim.steps = 6
    original = Trainer.losses
    calls = {"n": 0}

    def poisoned(self):
        calls["n"] += 1
        out = original(self)
        if calls["n"] == 5:
            out["total"] = out["total"] * float("nan")
        return out

    monkeypatch.setattr(Trainer, "losses", poisoned)
    with pytest.raises(FlexiClipError, match="diverged at step 5.*last good checkpoint"):
        animate(cfg, progress=False)
    from flexiclip.train.checkpoint import load_checkpoint

    assert load_checkpoint(tmp_path / "run" / "checkpoint.pt")["step"] == 3


def test_cli_animate_bad_inputs_are_one_line_errors(tmp_path, capsys):
    pip = str(example_path("pip.svg"))
    out = tmp_path / "out"
    out.mkdir()
    (out / "config.yaml").write_text("clipart: earlier\n")
    cases = [
        (["animate", pip, "--out", str(tmp_path / "a"), "--guidance", "target"], "needs --target"),
        (["animate", pip, "--out", str(tmp_path / "b"), "--guidance", "target", "--target",
          str(tmp_path / "missing.gif")], "missing.gif"),
        (["animate", pip, "--out", str(tmp_path / "c"), "--guidance", "sds"], "--prompt is required"),
        (["animate", pip, "--out", str(tmp_path / "d"), "--prompt", "x", "--model", str(tmp_path / "nomodel")],
         "nomodel"),
        (["animate", pip, "--out", str(out), "--prompt", "x", "--model", "tiny-random"], "already holds a run"),
        (["animate", pip, "--out", str(tmp_path / "e"), "--resume", "--prompt", "x"], "no run to resume"),
        (["animate", str(tmp_path / "nope.svg"), "--out", str(tmp_path / "f"), "--prompt", "x"], "not found"),
    ]
    for args, needle in cases:
        code = main(args)
        err = capsys.readouterr().err
        lines = [ln for ln in err.splitlines() if ln.startswith("flexiclip: error:")]
        assert code == 2 and len(lines) == 1 and needle in lines[0], (args, err)
        assert "Traceback" not in err
    assert (out / "config.yaml").read_text() == "clipart: earlier\n"


def test_cpu_runs_leave_a_core_free():
    from flexiclip.hardware import default_threads

    assert [default_threads(n) for n in (None, 1, 2, 3, 8, 64)] == [1, 1, 1, 2, 4, 4]
