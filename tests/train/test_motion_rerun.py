"""motion_rerun: a built-in motion whose trained clip broke runs again, lower or with another part."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from flexiclip.clipart.load import load
from flexiclip.mesh.build_mesh import build_mesh
from flexiclip.train.config import RunConfig
from flexiclip.train.motion_keys import motion_key_poses
from flexiclip.train.motion_rerun import RERUN_STEP, RERUNS, Reruns, rerun_config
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
