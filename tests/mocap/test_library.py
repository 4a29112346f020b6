"""The motion library: names, files, and the bundled clips in sync with their recipes."""

from __future__ import annotations

import pytest

from flexiclip.errors import InputError
from flexiclip.mocap.library import CLIPS, CLIPS_DIR, check_motion_file, library, resolve_motion
from flexiclip.mocap.recipes import RECIPES, clip_text
from flexiclip.motion.presets import available_motions


def test_library_lists_builtins_then_clips():
    names = list(library())
    assert names[: len(available_motions())] == list(available_motions())
    assert set(CLIPS) <= set(names) and not set(CLIPS) & set(available_motions())


def test_resolve_names_and_paths(tmp_path):
    assert resolve_motion("wave").kind == "builtin"
    punch = resolve_motion("punch")
    assert punch.kind == "clip" and punch.path == CLIPS_DIR / "punch.bvh"
    (tmp_path / "mine.bvh").write_text("x")
    assert resolve_motion(str(tmp_path / "mine.bvh")).path == tmp_path / "mine.bvh"
    with pytest.raises(InputError, match="unknown motion 'moonwalk'"):
        resolve_motion("moonwalk")


def test_check_refuses_part_and_bad_range():
    with pytest.raises(InputError, match="--part"):
        check_motion_file("punch", "left arm")
    with pytest.raises(InputError, match="--motion-range"):
        check_motion_file("punch", None, "5")
    check_motion_file("punch", None, "0:1")


@pytest.mark.parametrize("name", sorted(RECIPES))
def test_bundled_clip_is_its_recipe(name):
    # the committed file is what `python -m flexiclip.mocap.recipes` writes
    assert (CLIPS_DIR / CLIPS[name][0]).read_text(encoding="utf-8") == clip_text(name)


def test_clips_carry_their_licence():
    text = (CLIPS_DIR / "README.md").read_text(encoding="utf-8")
    assert "MIT" in text and all(CLIPS[n][0] in text for n in CLIPS)
