"""`flexiclip metrics` on a finished run."""

from __future__ import annotations

import json
import shutil

import pytest

from flexiclip.cli import main


@pytest.fixture(scope="module")
def run_dir(pip_run, tmp_path_factory):
    """A copy of the shared 8-frame Pip run (``pip_run``): these tests write metrics.json into it."""
    out = tmp_path_factory.mktemp("metrics") / "run"
    shutil.copytree(pip_run, out)
    return out


def test_metrics_prints_all_animation_metrics(run_dir, capsys):
    assert main(["metrics", str(run_dir)]) == 0
    table = capsys.readouterr().out
    for key in ("MV", "TC", "GD", "DS", "AE"):
        line = next(ln for ln in table.splitlines() if ln.startswith(key + " "))
        assert "—" not in line, line
    data = json.loads((run_dir / "metrics.json").read_text())
    assert all(isinstance(data[k], float) for k in ("MV", "TC", "GD", "DS", "AE"))
    assert data["CLIP"] is None and data["XCLIP"] is None and "CLIP" in data["skipped"]


def test_metrics_with_tiny_bitmap_models_prints_clip_and_xclip(run_dir, capsys):
    assert main(["metrics", str(run_dir), "--json", "--clip", "tiny", "--xclip", "tiny", "--device", "cpu"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert -1.0 <= data["CLIP"] <= 1.0 and -1.0 <= data["XCLIP"] <= 1.0


def test_metrics_refuses_a_folder_that_is_not_a_run(tmp_path, capsys):
    assert main(["metrics", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a FlexiClip run folder" in err[0]


def test_metrics_prints_and_writes_exactly_what_compute_run_metrics_returns(run_dir, capsys):
    from flexiclip.commands.metrics import METRIC_INFO
    from flexiclip.metrics.run_metrics import compute_run_metrics

    expected = compute_run_metrics(run_dir)
    assert expected["inputs"]["frames"] == 8
    assert main(["metrics", str(run_dir), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == expected
    assert json.loads((run_dir / "metrics.json").read_text()) == expected
    assert main(["metrics", str(run_dir)]) == 0
    table = capsys.readouterr().out.splitlines()
    for key in METRIC_INFO:
        line = next(ln for ln in table if ln.startswith(key + " "))
        value = expected[key]
        assert (f"{value:12.4f}" if value is not None else "—") in line, (key, line)
    assert json.loads((run_dir / "metrics.json").read_text()) == expected
