"""motion_rerun: a built-in motion whose trained clip broke runs again, lower or with another part."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from flexiclip.clipart.load import load
from flexiclip.mesh.build_mesh import build_mesh
from flexiclip.train.config import RunConfig
from flexiclip.train.motion_keys import motion_key_poses
from flexiclip.train.motion_rerun import RERUN_STEP, RERUNS, Attempt, Reruns, rerun_config
from tests._support.cliparts import EXAMPLES


@pytest.fixture(scope="module")
def pip():  # type: ignore[no-untyped-def]
    clip = load(EXAMPLES / "pip.svg", size=96)
    mesh = build_mesh(clip)
    rest = np.asarray(mesh.vertices, dtype=np.float64)
    kept = np.repeat(rest[None], 3, axis=0) + [3.0, -2.0]  # moved rigidly: the shape is kept
    broken = kept.copy()
    broken[1] = rest + (rest - rest.mean(0)) * [2.0, 0.0]  # frame 1 stretched 3x sideways
    return clip, mesh, kept, broken


def _cfg(**kw: object) -> RunConfig:
    return RunConfig(clipart=str(EXAMPLES / "pip.svg"), size=96, frames=16, motion="wave", **kw)  # type: ignore[arg-type]


def _poses(clip, part, amplitude):  # type: ignore[no-untyped-def]
    return motion_key_poses("wave", clip, frames=16, cycles=1.0, amplitude=amplitude, part=part)[1]


def test_a_kept_clip_is_not_rerun_and_a_broken_one_runs_again_lower(pip, caplog) -> None:  # type: ignore[no-untyped-def]
    clip, mesh, kept, broken = pip
    cfg = _cfg()
    assert rerun_config(cfg, Reruns(1.0, None), (None, 1.0), _poses(clip, None, 1.0), kept, mesh, clip) is None
    reruns = Reruns(1.0, None)
    with caplog.at_level(logging.WARNING):
        again = rerun_config(cfg, reruns, (None, 1.0), _poses(clip, None, 1.0), broken, mesh, clip)
    assert again is not None and again.motion_part is None and not again.motion_fit  # exactly this try
    assert again.motion_amplitude == pytest.approx(RERUN_STEP)
    assert "frame 1" in caplog.text and "runs again at amplitude 0.8" in caplog.text
    assert len(reruns.attempts) == 1 and reruns.attempts[0].stretch > 2.0


def test_when_lowering_does_not_help_wave_moves_an_untried_part(pip, caplog) -> None:  # type: ignore[no-untyped-def]
    clip, mesh, _, broken = pip
    cfg = _cfg()
    reruns = Reruns(1.0, None)
    first = rerun_config(cfg, reruns, (None, 1.0), _poses(clip, None, 1.0), broken, mesh, clip)
    assert first is not None
    with caplog.at_level(logging.WARNING):  # the same stretch at 0.8: lowering did not help
        second = rerun_config(first, reruns, (None, 0.8), _poses(clip, None, 0.8), broken, mesh, clip)
    assert second is not None and second.motion_part is not None
    assert second.motion_amplitude == pytest.approx(1.0)  # the other part at the asked amplitude
    assert not np.allclose(_poses(clip, second.motion_part, 1.0), _poses(clip, None, 1.0))  # really another limb
    assert f"moving the {second.motion_part}" in caplog.text


def test_no_try_is_left_for_an_asked_part_own_key_poses_or_no_motion_fit(pip) -> None:  # type: ignore[no-untyped-def]
    clip, mesh, _, broken = pip
    poses = _poses(clip, None, 1.0)
    asked = Reruns(1.0, "left arm")
    cfg = _cfg(motion_part="left arm")
    nxt = rerun_config(cfg, asked, ("left arm", 1.0), poses, broken, mesh, clip)
    assert nxt is not None and nxt.motion_part == "left arm"
    assert rerun_config(nxt, asked, ("left arm", 0.8), poses, broken, mesh, clip) is None  # no gain, part asked
    assert rerun_config(_cfg(), Reruns(1.0, None), None, poses, broken, mesh, clip) is None  # the user's key poses
    assert rerun_config(_cfg(motion_fit=False), Reruns(1.0, None), (None, 1.0), poses, broken, mesh, clip) is None
    many = Reruns(1.0, None)
    cfg = _cfg()
    for k in range(RERUNS + 1):
        amp = RERUN_STEP ** min(k, 2)
        out = rerun_config(cfg, many, (None, amp), _poses(clip, None, amp), broken * (1 + 0.2 * k), mesh, clip)
        if out is None:
            break
        cfg = out
    assert len(many.attempts) <= RERUNS + 1 and out is None


class _Motion:
    """A motion whose output is fixed meshes; it sets its posing warm start on every call, as the real one."""

    def __init__(self, vertices: np.ndarray) -> None:
        self.vertices, self.warm_rotations, self.calls = vertices, "training's", 0

    def __call__(self):  # type: ignore[no-untyped-def]
        import torch

        self.calls += 1
        self.warm_rotations = "the judge's"
        return type("Out", (), {"vertices": torch.as_tensor(self.vertices)})()


def _judge(pip, vertices, reruns, then=None):  # type: ignore[no-untyped-def]
    from types import SimpleNamespace

    from flexiclip.train.animate import _EarlyJudge

    clip, mesh, _, _ = pip
    key = SimpleNamespace(fitted=(reruns.asked_part, 1.0), poses=_poses(clip, reruns.asked_part, 1.0))
    judge = _EarlyJudge(_cfg(motion_part=reruns.asked_part), reruns, then)
    judge.c = SimpleNamespace(motion=_Motion(vertices), mesh=mesh, clipart=clip, key_poses=key)  # type: ignore[assignment]
    return judge


def test_a_clearly_broken_try_is_judged_after_the_early_step_and_a_kept_one_trains_on(pip) -> None:  # type: ignore[no-untyped-def]
    from flexiclip.train.animate import _Rerun
    from flexiclip.train.motion_rerun import EARLY_STEP, clearly_broken

    clip, mesh, kept, broken = pip
    assert clearly_broken(broken, mesh) and not clearly_broken(kept, mesh)
    seen: list[int] = []
    judge = _judge(pip, broken, Reruns(1.0, None), then=lambda step, total, record: seen.append(step))
    for step in range(1, EARLY_STEP):
        judge(step, 30, {})
    assert judge.c.motion.calls == 0 and seen == list(range(1, EARLY_STEP))  # type: ignore[union-attr]
    with pytest.raises(_Rerun) as again:
        judge(EARLY_STEP, 30, {})
    assert again.value.config.motion_amplitude == pytest.approx(RERUN_STEP) and not again.value.config.motion_fit
    assert judge.c.motion.warm_rotations == "training's"  # type: ignore[union-attr]  # training's warm start kept
    assert seen[-1] == EARLY_STEP  # the caller's callback (progress, Cancel) ran first
    keeps = _judge(pip, kept, Reruns(1.0, None))
    keeps(EARLY_STEP, 30, {})  # no raise: judged on its final clip, as before
    assert not keeps.judged and keeps.c.motion.warm_rotations == "training's"  # type: ignore[union-attr]


def test_a_broken_try_with_no_try_left_trains_to_its_end_judged_once(pip) -> None:  # type: ignore[no-untyped-def]
    from flexiclip.train.motion_rerun import EARLY_STEP

    _, _, _, broken = pip
    reruns = Reruns(1.0, None)
    reruns.attempts += [Attempt(None, RERUN_STEP**k, 3.0, np.zeros((1, 1, 2))) for k in range(RERUNS)]  # all used
    judge = _judge(pip, broken, reruns)
    judge(EARLY_STEP, 30, {})  # no raise
    assert judge.judged  # animate() then keeps this try without judging it again


def test_animate_starts_the_next_try_when_the_first_is_clearly_broken_early(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import flexiclip.train.animate as animate_module
    from flexiclip.train.motion_rerun import EARLY_STEP
    from flexiclip.train.trainer import Trainer
    from tests._support.runs import tiny_config

    steps: list[int] = []
    original = Trainer.train_step

    def counted(self):  # type: ignore[no-untyped-def]
        steps.append(self.step + 1)
        return original(self)

    verdicts = iter([True])  # the first try is clearly broken, the next ones are not
    monkeypatch.setattr(Trainer, "train_step", counted)
    monkeypatch.setattr(animate_module, "clearly_broken", lambda v, m: next(verdicts, False))
    real, calls = animate_module.rerun_config, []

    def judged(*a):  # type: ignore[no-untyped-def]  # the early call sees a broken clip (3x wide)
        calls.append(1)
        return real(*a[:4], a[4] * [3.0, 1.0], *a[5:]) if len(calls) == 1 else real(*a)

    monkeypatch.setattr(animate_module, "rerun_config", judged)
    cfg = tiny_config(tmp_path / "run", size=64, frames=8, face_area=0.004, motion="sway")
    cfg.optim.steps = 5
    result = animate_module.animate(cfg, progress=False)
    first_try = steps[: steps.index(1, 1)]
    assert first_try == list(range(1, EARLY_STEP + 1))  # stopped after the early step
    assert result.steps_done == 5 and steps[-5:] == [1, 2, 3, 4, 5]  # the next try trained in full
    saved = (tmp_path / "run" / "config.yaml").read_text(encoding="utf-8")
    assert "motion_amplitude: 0.8" in saved and "motion_fit: false" in saved


def test_a_rerun_reuses_the_tries_clipart_and_mesh(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """A rerun changes the motion only: its try is built on the first try's clipart and mesh."""
    import flexiclip.mesh.build_mesh as build_mesh_module
    import flexiclip.train.animate as animate_module
    import flexiclip.train.components as components_module
    from tests._support.runs import tiny_config

    built: list[str] = []
    # build_components imports build_mesh where it meshes: patched in its own module
    for module, name in ((components_module, "load_clipart_for"), (build_mesh_module, "build_mesh")):
        real_build = getattr(module, name)
        monkeypatch.setattr(module, name, lambda *a, _f=real_build, _n=name: (built.append(_n), _f(*a))[1])
    monkeypatch.setattr(animate_module, "clearly_broken", lambda v, m: False)
    real, calls, meshes = animate_module.rerun_config, [], []

    def judged(*a):  # type: ignore[no-untyped-def]  # the first try's clip is broken (3x wide)
        calls.append(1)
        meshes.append(a[5])
        return real(*a[:4], a[4] * [3.0, 1.0], *a[5:]) if len(calls) == 1 else real(*a)

    monkeypatch.setattr(animate_module, "rerun_config", judged)
    cfg = tiny_config(tmp_path / "run", size=64, frames=8, face_area=0.004, motion="sway")
    cfg.optim.steps = 4
    animate_module.animate(cfg, progress=False)
    assert len(calls) == 2 and meshes[0] is meshes[1]  # two tries, one mesh
    assert built == ["load_clipart_for", "build_mesh"]
    assert "motion_amplitude: 0.8" in (tmp_path / "run" / "config.yaml").read_text(encoding="utf-8")
