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
    ({"guidance": "sds", "motion": "wave"}, "keyframes"),  # a built-in motion makes its own key poses
])
def test_the_command_lines_inputs_pick_the_guidance_left_out(options: dict, guidance: str) -> None:
    """``flexiclip animate`` (``from_options``) without ``--guidance``: ``--keyframes`` and ``--target`` pick
    their prior, ``--motion`` keyframes; ``validate`` changes nothing and ``resolve`` gives the guidance."""
    cfg = RunConfig.from_options({"clipart": PIP, **options})
    cfg.validate()
    assert cfg.resolve().guidance == guidance


@pytest.mark.parametrize(("options", "message"), [
    ({"target": "dance.gif", "keyframes": KEYS}, "--target and --keyframes are two different priors"),
    ({"guidance": "keyframes", "keyframes": KEYS, "target": "dance.gif"}, "two different priors"),
    ({"guidance": "target", "target": "dance.gif", "keyframes": KEYS}, "two different priors"),
    ({"guidance": "keyframes", "motion": "wave", "target": "dance.gif"}, "--motion builds its own key poses"),
    ({"motion": "wave", "target": "dance.gif"}, "--motion builds its own key poses"),
    ({"motion": "wave", "keyframes": KEYS}, "--motion builds its own key poses"),
    ({"guidance": "keyframes", "target": "dance.gif"}, "--target has no use with --guidance keyframes"),
    ({"guidance": "target", "keyframes": KEYS}, "--keyframes has no use with --guidance target"),
    ({"guidance": "sds", "keyframes": KEYS, "prompt": "x"}, "--keyframes has no use with --guidance sds"),
    ({"guidance": "sds", "target": "dance.gif"}, "--target has no use with --guidance sds"),
    ({"guidance": "target"}, "--guidance target needs --target"),
])
def test_an_input_the_guidance_would_not_use_is_an_error(options: dict, message: str) -> None:
    with pytest.raises(InputError, match=message):
        RunConfig.from_options({"clipart": PIP, **options}).validate()


def test_a_config_built_in_python_keeps_the_guidance_it_names() -> None:
    """``RunConfig(...)`` is explicit: its default guidance is ``sds``, and key poses given beside it are an
    error rather than a switch of prior (only a built-in motion implies keyframes)."""
    with pytest.raises(InputError, match="--keyframes has no use with --guidance sds"):
        RunConfig(clipart=PIP, keyframes=KEYS).validate()
    assert RunConfig(clipart=PIP, motion="wave").resolve().guidance == "keyframes"
    assert RunConfig(clipart=PIP, keyframes=KEYS, guidance="keyframes").resolve().guidance == "keyframes"


def test_the_command_line_says_which_input_has_no_use(tmp_path, capsys, monkeypatch) -> None:
    """``--guidance sds --prompt hi --keyframes K`` on a machine without a model: one line about the key poses,
    not the offline prompt's pick of a motion (``hi`` would pick ``wave``) and then a complaint about it."""
    import torch

    from flexiclip.cli import main

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    out = tmp_path / "run"
    argv = ["animate", PIP, "--out", str(out), "--threads", "1", "--no-progress"]
    assert main([*argv, "--guidance", "sds", "--prompt", "hi", "--keyframes", KEYS]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["flexiclip: error: --keyframes has no use with --guidance sds; drop it or use --guidance keyframes"]
    assert main([*argv, "--prompt", "hi", "--target", str(tmp_path / "dance.gif"), "--keyframes", KEYS]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["flexiclip: error: --target and --keyframes are two different priors; give one of them"]
    assert not out.exists()
