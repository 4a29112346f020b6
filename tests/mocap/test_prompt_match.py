"""The offline prompt picks motions by words and synonyms."""

from __future__ import annotations

import pytest

from flexiclip.mocap.library import library
from flexiclip.mocap.prompt_match import FALLBACK, WORDS, fitting_library, match_prompt, stem


@pytest.mark.parametrize("prompt, motion", [
    ("the girl is waving", "wave"), ("say hello to everyone", "wave"), ("waves goodbye", "wave"),
    ("the boxer is punching", "punch"), ("a boxing kangaroo", "punch"), ("a karate kick", "punch"),
    ("doing jumping jacks in the gym", "jumping_jack"), ("a young man jumps up and down", "jump"),
    ("a bat is flapping its wings up and down", "flap"), ("a robot walking to work", "walk"),
    ("she nods yes", "nod"), ("a rapper moving to the rhythm of the music", "sway"),
])
def test_words_and_synonyms(prompt, motion):
    assert match_prompt(prompt)[0] == motion


def test_no_match_falls_back_and_says_nothing_matched():
    assert match_prompt("a teacup on a table") == (FALLBACK, [])


def test_only_allowed_motions_are_chosen():
    assert match_prompt("the boxer is punching and waving", ("wave", "sway"))[0] == "wave"


def test_every_motion_with_words_is_in_the_library():
    assert set(WORDS) <= set(library())


def test_stem():
    assert stem("waving") == stem("wave") == "wav" and stem("flapping") == "flap" and stem("jumps") == "jump"


def test_a_body_without_limbs_gets_no_clips():
    from flexiclip.rig.body import Body, BodyPart

    blob = Body(parts=(BodyPart("torso", None, (0, 1)),), names=(None, None), view="front", orientation="upright",
                up=(0.0, -1.0))
    fits = fitting_library(blob)
    assert "punch" not in fits and "sway" in fits
    assert match_prompt("the boxer is punching", fits)[0] != "punch"
