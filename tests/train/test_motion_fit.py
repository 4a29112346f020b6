"""fit_motion: a built-in motion whose preview would break the drawing moves another part
or a smaller amplitude, says so, and keeps the asked motion when it fits."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from flexiclip.clipart.load import load
from flexiclip.mesh.build_mesh import build_mesh
from flexiclip.rig.body_labels import body_of
from flexiclip.train.motion_fit import AMPLITUDE_STEPS, fit_motion, motion_candidates
from flexiclip.train.motion_keys import motion_key_poses
from tests._support.cliparts import EXAMPLES


@pytest.fixture(scope="module")
def pip():  # type: ignore[no-untyped-def]
    clip = load(EXAMPLES / "pip.svg", size=96)
    return clip, build_mesh(clip)


def test_candidates_start_with_the_asked_motion_and_only_lower_the_amplitude() -> None:
    clip = load(EXAMPLES / "pip.svg", size=96)
    body = body_of(clip.rig, mask=clip.alpha > 0.5, size=clip.size)
    cands = motion_candidates("wave", body, None, 1.2)
    assert cands[0] == (None, 1.2)
    assert {p for p, _ in cands} >= {None, "left arm", "right arm"}
    assert sorted({a for _, a in cands}, reverse=True) == [1.2 * s for s in AMPLITUDE_STEPS]
    assert motion_candidates("wave", body, "left arm", 1.0) == [("left arm", s) for s in AMPLITUDE_STEPS]
    assert {p for p, _ in motion_candidates("jump", body, None, 1.0)} == {None}


def test_a_motion_that_keeps_its_shape_is_used_as_asked(pip, caplog) -> None:  # type: ignore[no-untyped-def]
    clip, mesh = pip
    with caplog.at_level(logging.WARNING):
        fitted = fit_motion("wave", clip, mesh, frames=12, cycles=1.0, amplitude=1.0, stretch_limit=1e9)
    times, poses, loop = motion_key_poses("wave", clip, frames=12, cycles=1.0, amplitude=1.0)
    assert not fitted.changed and fitted.part is None and fitted.amplitude == 1.0
    np.testing.assert_array_equal(fitted.poses, poses)
    assert not caplog.records


def test_a_breaking_first_choice_gives_way_to_the_next_that_fits(pip, caplog) -> None:  # type: ignore[no-untyped-def]
    clip, mesh = pip
    wide = fit_motion("wave", clip, mesh, frames=12, cycles=1.0, amplitude=1.0, stretch_limit=1e9)
    asked = wide.preview.worst["stretch"]
    # a limit just under the first choice's preview stretch: it no longer fits, a smaller wave does
    limit = asked - 0.05
    with caplog.at_level(logging.WARNING):
        fitted = fit_motion("wave", clip, mesh, frames=12, cycles=1.0, amplitude=1.0, stretch_limit=limit)
    assert fitted.changed
    assert fitted.preview.worst["stretch"] <= limit
    assert (fitted.part, fitted.amplitude) != (None, 1.0)
    assert len(caplog.records) == 1 and "--no-motion-fit" in caplog.records[0].getMessage()
    # a limit nothing meets keeps the asked motion
    kept = fit_motion("wave", clip, mesh, frames=12, cycles=1.0, amplitude=1.0, stretch_limit=0.5)
    assert not kept.changed and kept.preview.worst["stretch"] == pytest.approx(asked)

