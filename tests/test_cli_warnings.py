"""The command's warnings: one line each, and a repeated one only once."""

from __future__ import annotations

import logging

import pytest

from flexiclip import cli


def test_a_repeated_warning_is_said_once_and_errors_always(monkeypatch: pytest.MonkeyPatch,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    class Noisy:
        HELP = "warns"

        @staticmethod
        def add_arguments(p: object) -> None:
            pass

        @staticmethod
        def run(args: object) -> int:
            log = logging.getLogger("flexiclip.test")
            for _ in range(3):
                log.warning("the body labels are uncertain\n(4 chains look like arms)")
            log.warning("another warning")
            log.error("an error")
            log.error("an error")
            return 0

    monkeypatch.setitem(cli.COMMANDS, "noisy", Noisy)
    root = logging.getLogger()
    monkeypatch.setattr(root, "handlers", [])  # basicConfig installs the command's handler afresh
    assert cli.main(["noisy"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err.count("flexiclip: warning: the body labels are uncertain (4 chains look like arms)") == 1
    assert err.count("flexiclip: warning: another warning") == 1
    assert err.count("flexiclip: warning: an error") == 2  # errors are never dropped
