"""The fast offline step: warm-started posing, coarse-to-fine size, no graph for X_{J^P}, early stop."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from flexiclip.mesh.jacobians import jacobians
from flexiclip.mesh.nearest_rotation import nearest_rotation
from flexiclip.train.animate import animate
from flexiclip.train.components import build_components, training_render_config
from flexiclip.train.config import RunConfig
from flexiclip.train.trainer import Trainer

from tests._support.runs import KEYFRAMES, tiny_config


def _config(tmp_path, size=64, **kw) -> RunConfig:
    kw = {"guidance": "keyframes", "keyframes": KEYFRAMES, **kw}
    return tiny_config(tmp_path / "run", size=size, frames=6, face_area=0.0025, prompt="a boy waves", **kw)


def test_warm_started_posing_converges_to_the_cold_rotation_aware_pose(tmp_path):
    cfg = _config(tmp_path)
    motion = build_components(cfg).motion
    assert motion.warm_iterations == 1 and motion.posing_iterations == 5
    with torch.no_grad():
        cold = motion().vertices_spatial  # first call: cold, all 5 iterations
        for _ in range(12):  # same parameters: each warm call is one more local/global iteration
            warm = motion().vertices_spatial
        motion.reset_warm_start()
        motion.posing_iterations = 100  # the fitted key pose (a raised arm) converges slowly
        converged = motion().vertices_spatial
    # the fixed point of the rotation-aware posing: R(∇V^P) reproduces V^P
    jac = jacobians(converged, motion.rest_inverse, motion.faces)
    resolved = motion.solver.solve(nearest_rotation(jac), motion.trajectory.keypoint_trajectories(cfg.frames))
    assert (resolved - converged).abs().max() < 1e-3
    assert (warm - converged).abs().max() <= (cold - converged).abs().max() + 1e-6
    assert (warm - converged).abs().max() < 0.05


def test_coarse_training_size_for_offline_priors_only(tmp_path):
    cfg = _config(tmp_path, size=256)
    assert training_render_config(cfg).size == 128
    cfg.train_size = None
    assert training_render_config(cfg).size == 256
    cfg.train_size, cfg.guidance, cfg.model = 128, "sds", "tiny-random"
    assert training_render_config(cfg).size == 256  # the VAE sees the full frames


def test_reference_video_is_rendered_without_an_autograd_graph(tmp_path):
    for guidance in ("keyframes", "sds"):
        cfg = _config(tmp_path, guidance=guidance, model="tiny-random",
                      keyframes=None if guidance == "sds" else KEYFRAMES)
        comps = build_components(cfg)
        seen = {}
        original = comps.guidance

        def spy(video, reference=None, seen=seen, original=original, **kw):
            seen["video"], seen["reference"] = video, reference
            return original(video, reference=reference, **kw)

        comps.guidance = spy
        Trainer(cfg, comps, tmp_path).losses()
        assert seen["video"].requires_grad and seen["video"].grad_fn is not None
        assert not seen["reference"].requires_grad and seen["reference"].grad_fn is None, guidance


def test_plateau_stops_early_and_says_so(tmp_path):
    cfg = _config(tmp_path)
    cfg.optim.steps, cfg.optim.warmup_steps = 60, 1
    cfg.optim.plateau_patience, cfg.optim.plateau_tolerance = 3, 0.5  # "50% better" never comes
    result = animate(cfg, progress=False)
    records = [json.loads(x) for x in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    assert result.steps_done == len(records) < 60
    assert records[-1].get("stopped") == "plateau" and all("stopped" not in r for r in records[:-1])
    assert (tmp_path / "run" / "animation.gif").is_file()
    cfg.optim.plateau_patience = 0  # off: all steps run
    cfg.optim.steps = 8
    cfg.out = str(tmp_path / "all")
    assert animate(cfg, progress=False).steps_done == 8


def test_resume_restores_the_warm_start(tmp_path):
    cfg = _config(tmp_path)
    cfg.optim.steps = 3
    comps = build_components(cfg)
    trainer = Trainer(cfg, comps, tmp_path)
    for _ in range(3):
        trainer.train_step()
    trainer.checkpoint()
    again = Trainer(cfg, build_components(cfg), tmp_path)
    again.resume()
    assert torch.equal(again.c.motion.warm_rotations, comps.motion.warm_rotations)
    np.testing.assert_array_equal(trainer.train_step()["total"], again.train_step()["total"])


def test_a_warm_started_offline_run_stops_before_the_warm_up_ends(tmp_path):
    # the trajectories start fitted to the key poses: the loss is near its floor from step 1,
    # and the offline rule (raw loss, patience 4) ends the run long before the 50-step warm-up
    cfg = _config(tmp_path)
    cfg.optim.steps = 45
    assert cfg.optim.warmup_steps == 50 and cfg.optim.plateau_patience is None
    result = animate(cfg, progress=False)
    records = [json.loads(x) for x in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    assert result.steps_done == len(records) < 45 and records[-1].get("stopped") == "plateau"
    losses = [r["total"] for r in records]
    best = min(range(len(losses)), key=losses.__getitem__)
    assert len(losses) - 1 - best <= 6  # stopped within the patience of its best step
    # the same run from the rest pose (no fit) may not stop before the warm-up's end
    cfg.optim.fit_key_poses, cfg.out = False, str(tmp_path / "cold")
    assert animate(cfg, progress=False).steps_done == 45


def test_the_key_pose_prior_runs_on_the_cells_with_the_dense_losses_and_gradients(tmp_path):
    cfg = _config(tmp_path)
    comps = build_components(cfg)
    trainer = Trainer(cfg, comps, tmp_path / "run")
    keep = trainer._cells_to_keep()
    assert keep is not None and keep.numel() > 0  # Pip's key poses: most of the canvas is background
    calls = {"cells": 0, "dense": 0}
    render_pair_cells, render_pair = comps.renderer.render_pair_cells, comps.renderer.render_pair

    def count(name, fn):
        def wrapped(*args, **kwargs):
            calls[name] += 1
            return fn(*args, **kwargs)
        return wrapped

    comps.renderer.render_pair_cells = count("cells", render_pair_cells)
    comps.renderer.render_pair = count("dense", render_pair)
    params = [p for p in comps.motion.parameters() if p.requires_grad]

    def losses_and_grads():
        comps.motion.reset_warm_start()
        trainer.generator.manual_seed(5)  # the flow score's noise level: the same draw for both
        losses = trainer.losses()
        grads = torch.autograd.grad(losses["total"], params, allow_unused=True)
        return {k: float(v.detach()) for k, v in losses.items()}, grads

    cell_losses, cell_grads = losses_and_grads()
    assert calls == {"cells": 1, "dense": 0}
    trainer._cells_to_keep = lambda: None  # the dense frames, as before the cells path
    dense_losses, dense_grads = losses_and_grads()
    assert calls == {"cells": 1, "dense": 1}
    assert cell_losses.keys() == dense_losses.keys() and "flow_score" in cell_losses
    for name, value in dense_losses.items():
        assert cell_losses[name] == pytest.approx(value, rel=1e-5, abs=1e-10), name
    for cell, dense in zip(cell_grads, dense_grads):
        if dense is not None:
            torch.testing.assert_close(cell, dense, rtol=1e-4, atol=1e-7)


def test_the_diffusion_prior_and_chunked_renders_keep_the_dense_frames(tmp_path):
    cfg = _config(tmp_path, guidance="sds", model="tiny-random", keyframes=None)
    assert Trainer(cfg, build_components(cfg), tmp_path / "a")._cells_to_keep() is None
    cfg = _config(tmp_path)
    cfg.render.chunk_frames = 2
    assert Trainer(cfg, build_components(cfg), tmp_path / "b")._cells_to_keep() is None
