"""The library's entry points (``flexiclip.animate``, ``export_run``, ``compute_metrics``),
``RunConfig.from_options`` / ``validate`` / ``resolve``, and the lazy package namespace."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import flexiclip
from flexiclip.errors import InputError
from flexiclip.examples import example_path
from flexiclip.train.config import RunConfig
from flexiclip.train.config_io import config_from_dict, config_to_dict, load_config

PIP = str(example_path("pip.svg"))
TINY = {"frames": 4, "size": 32, "steps": 2}


def test_import_flexiclip_is_light_and_names_load_on_first_use() -> None:
    code = ("import sys, flexiclip\n"
            "light = [m for m in ('torch', 'numpy', 'PIL', 'flexiclip.api') if m in sys.modules]\n"
            "names = [flexiclip.animate, flexiclip.prepare, flexiclip.export_run, flexiclip.RunConfig,\n"
            "         flexiclip.Clipart, flexiclip.Mesh, flexiclip.Rig, flexiclip.load, flexiclip.build_mesh,\n"
            "         flexiclip.PoissonSolver, flexiclip.motion_names, flexiclip.builtin_motion]\n"
            "print(light, flexiclip.example_path('pip.svg').is_file(), flexiclip.EXAMPLES.is_dir(),\n"
            "      sorted(flexiclip.motion_names())[:2])\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[] True True ['flap', 'jump']"
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        flexiclip.nothing  # noqa: B018


def test_from_options_maps_animate_options_and_refuses_unknown_names() -> None:
    cfg = RunConfig.from_options({"clipart": Path(PIP), "out": Path("runs/x"), "motion": "wave", "cycles": 2.0,
                                  "frames": 16, "size": 128, "steps": 30, "no_flow": True, "train_size": 0,
                                  "threads": 3, "resume": False})
    assert (cfg.clipart, cfg.out, cfg.motion, cfg.motion_cycles) == (PIP, "runs/x", "wave", 2.0)
    assert (cfg.frames, cfg.size, cfg.render.size, cfg.optim.steps) == (16, 128, 128, 30)
    assert cfg.optim.use_flow is False and cfg.train_size is None
    assert RunConfig.from_options({"cycles": 3.0}).motion_cycles == 1.0  # only with a motion
    with pytest.raises(InputError, match="unknown options of `flexiclip animate`: frame, stpes"):
        RunConfig.from_options({"frame": 8, "stpes": 3})


def test_render_size_follows_size() -> None:
    cfg = RunConfig(prompt="a boy waves", size=64)
    assert cfg.render.size == 64 and cfg.render.supersample == 1
    cfg.size = 48
    assert cfg.render.size == 48
    data = config_to_dict(cfg)
    data["render"]["size"] = 999  # a hand-edited config.yaml: size wins
    assert config_from_dict(RunConfig, data).render.size == 48
    cfg.render.size = 32  # written past size: validate says so
    with pytest.raises(InputError, match="derived from size"):
        cfg.validate()


def test_validate_only_checks_and_resolve_fills_in() -> None:
    cfg = RunConfig(clipart=PIP, motion="wave")  # guidance left at sds: the motion implies keyframes
    before = config_to_dict(cfg)
    cfg.validate()
    assert config_to_dict(cfg) == before
    resolved = cfg.resolve()
    assert (resolved.guidance, resolved.device) == ("keyframes", "cuda" if _cuda() else "cpu")
    assert config_to_dict(cfg) == before  # a new config: the original is as it was
    with pytest.raises(InputError, match="--prompt is required with --guidance sds"):
        RunConfig(clipart=PIP).validate()
    with pytest.raises(InputError, match="--motion builds its own key poses"):
        RunConfig(clipart=PIP, motion="wave", guidance="target", target="t.gif").validate()
    with pytest.raises(InputError, match="unknown motion 'spin'; choose from sway, jump"):
        RunConfig(clipart=PIP, motion="spin").validate()


def _cuda() -> bool:
    import torch

    return torch.cuda.is_available()


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> flexiclip.RunResult:
    out = tmp_path_factory.mktemp("api") / "run"
    return flexiclip.animate(RunConfig.from_options({"clipart": PIP, "out": out, "motion": "sway", **TINY}))


def test_animate_returns_what_it_wrote(tiny_run) -> None:
    run = tiny_run.run_dir
    assert tiny_run.steps_run == 2 and tiny_run.stopped in (None, "plateau")
    assert tiny_run.final_loss == json.loads((run / "log.jsonl").read_text().splitlines()[-1])["total"]
    assert {"gif", "mp4", "svg", "lottie", "contact_sheet", "trajectories"} <= set(tiny_run.files)
    assert all(p.parent == run and p.is_file() for p in tiny_run.files.values())
    assert load_config(run / "config.yaml").guidance == "keyframes"  # resolved, but ...
    assert load_config(run / "config.yaml").device == "auto"  # ... the device is kept as asked


def test_animate_refuses_a_folder_holding_a_run_unless_told(tiny_run) -> None:
    cfg = RunConfig.from_options({"clipart": PIP, "out": tiny_run.run_dir, "motion": "sway", **TINY})
    with pytest.raises(InputError, match="already holds a run"):
        flexiclip.animate(cfg)


def test_export_run_and_compute_metrics(tiny_run) -> None:
    written = flexiclip.export_run(tiny_run.run_dir, ["lottie", "svg"])
    assert [p.name for p in written] == ["animation.svg", "animation.json"]
    metrics = flexiclip.compute_metrics(tiny_run.run_dir)
    assert metrics["MV"] is not None and metrics["CLIP"] is None
    assert json.loads((tiny_run.run_dir / "metrics.json").read_text())["MV"] == metrics["MV"]
    with pytest.raises(InputError, match="not a FlexiClip run folder"):
        flexiclip.export_run(tiny_run.run_dir / "frames")


def test_prepare_writes_rig_mesh_and_preview(tmp_path) -> None:
    res = flexiclip.prepare(Path(PIP), tmp_path, size=64)
    assert [p.name for p in (res.rig_json, res.mesh_npz, res.mesh_png)] == ["rig.json", "mesh.npz", "mesh.png"]
    assert res.mesh.num_faces > 0 and res.clipart.rig.num_keypoints > 0
