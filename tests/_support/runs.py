"""Tiny ``flexiclip animate`` runs of the bundled Pip for the tests: configs, argument lists, snapshots."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from flexiclip.train.config import RunConfig

from tests._support.cliparts import EXAMPLES

PIP = str(EXAMPLES / "pip.svg")
#: Pip's bundled cheering key poses (the keyframes guidance of most test runs).
KEYFRAMES = str(EXAMPLES / "pip_cheer_keyframes.json")


def tiny_config(out: Path | str, *, size: int, frames: int, clipart: Path | str = PIP,
                face_area: float | None = None, **fields: Any) -> RunConfig:
    """A CPU run config of ``clipart`` (Pip) at ``size`` px for ``frames`` frames.

    The training render is at ``size`` too; ``face_area`` (a fraction of ``size²``) sets
    ``mesh.max_area`` for a coarse mesh (0.0025: a few hundred faces). ``fields`` are
    further ``RunConfig`` fields (``prompt``, ``guidance``, ``keyframes``, ...).
    """
    cfg = RunConfig(clipart=str(clipart), out=str(out), size=size, frames=frames, device="cpu", **fields)
    cfg.render.size = size
    if face_area is not None:
        cfg.mesh.max_area = size * size * face_area
    return cfg


def animate_argv(out: Path, *extra: str, frames: int, size: int, steps: int) -> list[str]:
    """``flexiclip animate`` arguments of a tiny Pip run into ``out`` (no progress bar, one thread), then ``extra``."""
    return ["animate", PIP, "--out", str(out), "--frames", str(frames), "--size", str(size), "--steps", str(steps),
            "--no-progress", "--threads", "1", *extra]


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file below ``folder`` → its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}

#: The shared finished run (the ``pip_run`` fixture): Pip swaying, 8 frames at 96 px, 10 steps.
PIP_RUN_SIZE, PIP_RUN_FRAMES = 96, 8


def pip_run_config(out: Path) -> RunConfig:
    """The config of the ``pip_run`` fixture (the issue's short check runs use ``sway``)."""
    cfg = tiny_config(out, size=PIP_RUN_SIZE, frames=PIP_RUN_FRAMES, face_area=0.002, prompt="a boy cheers",
                      motion="sway")
    cfg.optim.steps = 10
    return cfg


def animate_killed_at_step(cfg: RunConfig, monkeypatch: Any, step: int) -> None:
    """Run ``animate(cfg)`` and kill it (a ``RuntimeError("killed")``) as training step ``step``
    (1-based) begins, as a crash would; the trainer is restored afterwards."""
    import pytest

    from flexiclip.train.animate import animate
    from flexiclip.train.trainer import Trainer

    original, calls = Trainer.train_step, {"n": 0}

    def crashing(self: Trainer) -> Any:
        calls["n"] += 1
        if calls["n"] == step:
            raise RuntimeError("killed")
        return original(self)

    monkeypatch.setattr(Trainer, "train_step", crashing)
    with pytest.raises(RuntimeError, match="killed"):
        animate(cfg, progress=False)
    monkeypatch.setattr(Trainer, "train_step", original)


def assert_same_run_files(a: Path, b: Path) -> list[str]:
    """Two run folders hold the same files with the same content (pictures and arrays decoded,
    the log and videos left out); returns the names."""
    import numpy as np
    from PIL import Image

    names = sorted(p.relative_to(a).as_posix() for p in Path(a).rglob("*") if p.is_file())
    assert names == sorted(p.relative_to(b).as_posix() for p in Path(b).rglob("*") if p.is_file())
    for name in names:
        x, y = Path(a) / name, Path(b) / name
        if name.endswith(".png"):
            assert np.array_equal(np.asarray(Image.open(x)), np.asarray(Image.open(y))), name
        elif name.endswith(".npz"):
            with np.load(x) as u, np.load(y) as v:
                assert sorted(u.files) == sorted(v.files), name
                assert all(np.array_equal(u[k], v[k]) for k in u.files), name
        elif name.endswith((".svg", ".json", ".gif", ".webp")):
            assert x.read_bytes() == y.read_bytes(), name
    return names
