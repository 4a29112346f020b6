"""`flexiclip batch --clip/--xclip`: the summary's CLIP and X-CLIP columns are filled (they were
always empty: no job was ever given a model), and every config rule is checked before a run."""

from __future__ import annotations

import csv
import json
import shutil

from flexiclip.batch.job_spec import JobSchema, validate_jobs
from flexiclip.batch.jobs_file import read_jobs_file
from flexiclip.cli import main
from flexiclip.commands.animate import add_arguments
from flexiclip.examples import example_path


def test_batch_with_clip_and_xclip_models_fills_their_columns(tmp_path) -> None:
    shutil.copy(example_path("pip.svg"), tmp_path / "pip.svg")
    shutil.copy(example_path("pip_rig.json"), tmp_path / "pip_rig.json")
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text(json.dumps({"name": "sway", "clipart": "pip.svg", "motion": "sway", "frames": 4, "size": 32,
                                "steps": 2, "prompt": "a boy sways"}) + "\n")
    out = tmp_path / "out"
    argv = ["batch", str(jobs), "--out", str(out), "--device", "cpu", "--no-progress"]
    assert main([*argv, "--clip", "tiny", "--xclip", "tiny"]) == 0
    with (out / "summary.csv").open() as f:
        row = next(csv.DictReader(f))
    assert row["status"] == "done" and row["CLIP"] and row["XCLIP"], row
    assert -1.0 <= float(row["CLIP"]) <= 1.0 and -1.0 <= float(row["XCLIP"]) <= 1.0
    metrics = json.loads((out / "sway" / "metrics.json").read_text())
    assert metrics["CLIP"] == float(row["CLIP"]) and metrics["inputs"]["prompt"] == "a boy sways"


def test_a_prompt_less_sds_row_is_invalid_before_anything_runs(tmp_path) -> None:
    shutil.copy(example_path("pip.svg"), tmp_path / "pip.svg")
    jobs = tmp_path / "jobs.yaml"
    jobs.write_text("- {name: silent, clipart: pip.svg}\n- {name: said, clipart: pip.svg, prompt: a boy waves}\n")
    good, bad = validate_jobs(read_jobs_file(jobs), JobSchema(add_arguments), jobs, tmp_path / "out")
    assert [j.name for j in good] == ["said"]
    assert [(b.name, b.reason) for b in bad] == [("silent", "--prompt is required with --guidance sds")]
