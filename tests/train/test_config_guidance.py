"""RunConfig: the guidance that --motion, --keyframes and --target imply, and the inputs no guidance would use."""

from __future__ import annotations

import pytest

from flexiclip.errors import InputError
from flexiclip.examples import example_path
from flexiclip.train.config import RunConfig

PIP = str(example_path("pip.svg"))
KEYS = str(example_path("pip_wave_keyframes.json"))


@pytest.mark.parametrize(("options", "guidance"), [
    ({"prompt": "a cat"}, "sds"),
    ({"motion": "wave"}, "keyframes"),
    ({"keyframes": KEYS}, "keyframes"),
    ({"keyframes": KEYS, "prompt": "waving"}, "keyframes"),  # the prompt is only the run's caption then
    ({"target": "dance.gif"}, "target"),
    ({"guidance": "target", "target": "dance.gif"}, "target"),
    ({"guidance": "keyframes", "keyframes": KEYS}, "keyframes"),
])
def test_an_input_left_at_the_default_guidance_picks_its_own(options: dict, guidance: str) -> None:
    cfg = RunConfig(clipart=PIP, **options)
    assert cfg.implied_guidance == guidance
    cfg.validate()
    assert cfg.guidance == options.get("guidance", "sds")  # validate changes nothing; resolve fills it in
    assert cfg.resolve().guidance == guidance


@pytest.mark.parametrize(("options", "message"), [
    ({"target": "dance.gif", "keyframes": KEYS}, "--target and --keyframes are two different priors"),
    ({"guidance": "keyframes", "keyframes": KEYS, "target": "dance.gif"}, "two different priors"),
    ({"guidance": "target", "target": "dance.gif", "keyframes": KEYS}, "two different priors"),
    ({"guidance": "keyframes", "motion": "wave", "target": "dance.gif"}, "--motion builds its own key poses"),
    ({"motion": "wave", "target": "dance.gif"}, "--motion builds its own key poses"),
    ({"guidance": "keyframes", "target": "dance.gif"}, "--target has no use with --guidance keyframes"),
    ({"guidance": "target", "keyframes": KEYS}, "--keyframes has no use with --guidance target"),
    ({"guidance": "target"}, "--guidance target needs --target"),
])
def test_an_input_the_guidance_would_not_use_is_an_error(options: dict, message: str) -> None:
    with pytest.raises(InputError, match=message):
        RunConfig(clipart=PIP, **options).validate()
