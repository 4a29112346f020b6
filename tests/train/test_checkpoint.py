"""checkpoint.pt: only FlexiClip's own format loads, whatever else the file holds."""

from __future__ import annotations

import pytest
import torch

from flexiclip.errors import InputError
from flexiclip.train.checkpoint import CHECKPOINT_FORMAT, load_checkpoint, save_checkpoint


def test_a_checkpoint_of_another_format_is_refused_even_with_the_right_keys(tmp_path) -> None:
    path = tmp_path / "checkpoint.pt"
    save_checkpoint(path, {"step": 3, "motion": {"w": torch.zeros(2)}})
    assert load_checkpoint(path)["format"] == CHECKPOINT_FORMAT
    state = torch.load(path, weights_only=True)
    for tag in ("flexiclip-checkpoint-v0", None):  # an older layout, or none at all
        if tag is None:
            state.pop("format")
        else:
            state["format"] = tag
        torch.save(state, path)
        with pytest.raises(InputError, match="is not a FlexiClip checkpoint"):
            load_checkpoint(path)
    torch.save([1, 2, 3], path)
    with pytest.raises(InputError, match="is not a FlexiClip checkpoint"):
        load_checkpoint(path)
    with pytest.raises(InputError, match="no checkpoint to resume from"):
        load_checkpoint(tmp_path / "missing.pt")
