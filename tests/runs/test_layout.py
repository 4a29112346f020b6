"""``flexiclip.runs.layout``: the run folder's names and rules, in one place."""

from __future__ import annotations

import pytest

from flexiclip.errors import InputError
from flexiclip.runs import layout


def test_every_file_animate_writes_is_flexiclips_and_user_files_are_not() -> None:
    for name in (*layout.RUN_OUTPUTS, *layout.DERIVED_OUTPUTS, *layout.ANIMATION_FILES.values(),
                 "animation_hq.webm", ".animation.gif.tmp-123-ab"):
        assert layout.is_run_output(name), name
    for name in ("notes.txt", layout.MESH_PREVIEW, "batch_job.json", "job.log", "frames.zip"):
        assert not layout.is_run_output(name), name
    assert set(layout.RUN_MARKERS) <= set(layout.RUN_OUTPUTS)
    assert set(layout.PREPARED_OUTPUTS) <= set(layout.RUN_OUTPUTS)


def test_run_marker_and_run_dir(tmp_path) -> None:
    assert layout.run_marker(tmp_path) is None and layout.run_marker(tmp_path / "missing") is None
    (tmp_path / layout.CHECKPOINT).write_bytes(b"")
    assert layout.run_marker(tmp_path) == layout.CHECKPOINT
    (tmp_path / layout.CONFIG).write_text("{}")
    assert layout.run_marker(tmp_path) == layout.CONFIG  # the first marker in RUN_MARKERS' order
    assert not layout.is_run_dir(tmp_path)  # started, not finished
    with pytest.raises(InputError, match=r"is not a FlexiClip run folder \(missing trajectories.json\)"):
        layout.require_run_dir(tmp_path)
    (tmp_path / layout.TRAJECTORIES).write_text("{}")
    assert layout.is_run_dir(tmp_path) and layout.require_run_dir(str(tmp_path)) == tmp_path
