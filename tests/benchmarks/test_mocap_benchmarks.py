"""The issue-21 benchmarks' own pieces: the prompt table and the motion files they generate."""

from __future__ import annotations

import json

import pytest

from benchmarks.quality import mocap_retarget, offline_prompt
from flexiclip.mocap.load import load_clip


def test_offline_prompt_table(tmp_path, capsys):
    prompts = tmp_path / "prompts.json"
    prompts.write_text(json.dumps({"boxer": "the boxer is punching", "kid": "waving hello"}))
    assert offline_prompt.main(["--prompts", str(prompts)]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [(r["clipart"], r["motion"]) for r in rows] == [("boxer", "punch"), ("kid", "wave")]


@pytest.mark.parametrize("name", ["punch", "cmu", "rokoko", "mixamorig", "openpose", "coco"])
def test_benchmark_motion_files_load(tmp_path, name):
    clip = load_clip(mocap_retarget.motion_file(name, tmp_path))
    assert {"left_shoulder", "left_elbow", "right_knee"} <= set(clip.joints)
    if name in mocap_retarget.GENERATED:
        assert clip.family == mocap_retarget.GENERATED[name][0]
