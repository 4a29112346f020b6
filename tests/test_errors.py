"""errors.require_extra: a missing optional package is a one-line error naming its extra."""

from __future__ import annotations

import pytest

from flexiclip.errors import FlexiClipError, MissingExtraError, require_extra


def test_require_extra_names_the_missing_module_and_the_extra() -> None:
    with pytest.raises(MissingExtraError) as info:
        require_extra(("json", "no_such_module_xyz"), "diffusion", "the diffusion prior")
    message = str(info.value)
    assert "no_such_module_xyz" in message and "json" not in message.split("needs")[1].split("which")[0]
    assert "[diffusion]" in message and "\n" not in message
    assert isinstance(info.value, FlexiClipError) and info.value.exit_code == 2


def test_require_extra_passes_when_everything_is_installed() -> None:
    require_extra(("json", "math"), "diffusion", "anything")  # no exception
