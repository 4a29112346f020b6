"""`flexiclip batch`: jobs files, failure isolation, skip / resume, summaries, Ray.

Jobs are tiny (4 frames, 32 px, 3 steps) keyframes runs of the bundled Pip.
"""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

from flexiclip.batch.job_spec import JobSchema, validate_jobs
from flexiclip.batch.jobs_file import read_jobs_file
from flexiclip.cli import build_parser, main
from flexiclip.commands.animate import add_arguments as add_animate_arguments
from flexiclip.examples import example_path
from flexiclip.train.trainer import Trainer

HOSTILE_SVG = """<?xml version="1.0"?>
<!DOCTYPE svg [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>
<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"><text>&b;</text></svg>
"""
TINY = {"guidance": "keyframes", "keyframes": "pip_cheer_keyframes.json", "frames": 4, "size": 32,
        "steps": 3, "checkpoint_every": 1}


def job_folder(tmp_path):
    """A folder with Pip, its rig and key poses, and a hostile SVG (relative paths in jobs)."""
    folder = tmp_path / "jobs"
    folder.mkdir()
    for name in ("pip.svg", "pip_rig.json", "pip_cheer_keyframes.json"):
        shutil.copy(example_path(name), folder / name)
    (folder / "hostile.svg").write_text(HOSTILE_SVG)
    return folder


def write_csv(path, rows):
    columns = list(dict.fromkeys(k for r in rows for k in r))
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
    return path


THREE_JOBS = [{"name": "wave", "clipart": "pip.svg", **TINY, "seed": 0},
              {"name": "wave-seed1", "clipart": "pip.svg", **TINY, "seed": 1},
              {"name": "evil", "clipart": "hostile.svg", **TINY}]


def summary(out):
    with (out / "summary.csv").open() as f:
        return {r["name"]: r for r in csv.DictReader(f)}


@pytest.fixture(scope="module")
def local_batch(tmp_path_factory):
    """The 3-job batch (2 good, 1 hostile) run once with the local executor, in-process."""
    folder = job_folder(tmp_path_factory.mktemp("local"))
    jobs = write_csv(folder / "jobs.csv", THREE_JOBS)
    out = folder.parent / "out"
    code = main(["batch", str(jobs), "--out", str(out), "--device", "cpu", "--no-progress"])
    return jobs, out, code


def test_local_batch_isolates_a_hostile_clipart(local_batch, capsys):
    jobs, out, code = local_batch
    assert code == 1
    rows = summary(out)
    assert [r["status"] for r in rows.values()] == ["done", "done", "failed"]
    for name in ("wave", "wave-seed1"):
        assert (out / name / "animation.gif").is_file() and (out / name / "trajectories.json").is_file()
        assert rows[name]["error"] == "" and int(rows[name]["steps"]) == 3
        assert float(rows[name]["MV"]) > 0 and float(rows[name]["GD"]) >= 0  # metrics of `flexiclip metrics`
        assert json.loads((out / name / "metrics.json").read_text())["MV"] == pytest.approx(float(rows[name]["MV"]))
    assert not (out / "evil" / "animation.gif").exists()
    assert "DOCTYPE" in rows["evil"]["error"] and "\n" not in rows["evil"]["error"]
    doc = json.loads((out / "summary.json").read_text())
    assert (doc["done"], doc["failed"]) == (2, 1)
    assert [j["name"] for j in doc["jobs"]] == ["wave", "wave-seed1", "evil"]
    # different seeds give different motions: the summary is not one run copied
    assert rows["wave"]["MV"] != rows["wave-seed1"]["MV"]
    assert sorted(p.name for p in out.iterdir()) == ["evil", "summary.csv", "summary.json", "wave", "wave-seed1"]


def test_rerun_skips_done_jobs(local_batch, tmp_path, monkeypatch, capsys):
    jobs, first, _ = local_batch
    out = shutil.copytree(first, tmp_path / "out", copy_function=shutil.copy2)  # keep the fixture's folder as it is
    gif_time = (out / "wave" / "animation.gif").stat().st_mtime_ns
    before = summary(out)
    attempted = []

    def no_run(cfg, **kwargs):  # a rerun must not start the finished jobs again
        attempted.append(Path(cfg.out).name)
        raise RuntimeError("not expected to run")

    monkeypatch.setattr("flexiclip.api.animate", no_run)
    assert main(["batch", str(jobs), "--out", str(out), "--device", "cpu", "--no-progress"]) == 1
    assert attempted == ["evil"]  # only the failed job is tried again
    after = summary(out)
    for name in ("wave", "wave-seed1"):
        assert after[name] == before[name]
    assert (out / "wave" / "animation.gif").stat().st_mtime_ns == gif_time
    assert "done*" in capsys.readouterr().out


def test_interrupted_job_resumes_from_its_checkpoint(local_batch, tmp_path, monkeypatch):
    """Interrupted in-process; the rerun resumes it in a worker process, which dies once
    more (test hook) and is retried: the result is still the uninterrupted run's."""
    jobs, local_out, _ = local_batch  # 'wave' there ran uninterrupted
    jobs = write_csv(jobs.with_name("wave_only.csv"), THREE_JOBS[:1])
    out = tmp_path / "out"
    original = Trainer.train_step

    def interrupted(self):
        if self.out.name == "wave" and self.step == 2:  # after the checkpoint at step 2 of 3
            raise KeyboardInterrupt
        return original(self)

    monkeypatch.setattr(Trainer, "train_step", interrupted)
    argv = ["batch", str(jobs), "--out", str(out), "--device", "cpu", "--no-progress"]
    assert main(argv) == 130
    assert "wave" not in summary(out) and (out / "wave" / "checkpoint.pt").is_file()
    monkeypatch.setattr(Trainer, "train_step", original)
    monkeypatch.setenv("FLEXICLIP_BATCH_CRASH_ONCE", "wave")  # its process dies at once (a checkpoint exists)
    assert main([*argv, "--workers", "2", "--cpus-per-job", "1"]) == 0
    assert (out / "wave" / ".crashed_once").exists()
    record = json.loads((out / "wave" / "batch_job.json").read_text())
    assert record["resumed"] and record["attempt"] == 3 and record["status"] == "done"
    steps = [json.loads(x)["step"] for x in (out / "wave" / "log.jsonl").read_text().splitlines()]
    assert steps == [1, 2, 3]
    traj = [json.loads((o / "wave" / "trajectories.json").read_text())["keypoints"] for o in (local_out, out)]
    assert traj[0] == traj[1]  # the resumed run is the uninterrupted one


@pytest.mark.parametrize("fmt, text, line, needle", [
    ("csv", "name,guidance\nonly,keyframes\n", 2, "missing 'clipart'"),
    ("jsonl", '{"name": "a", "clipart": "pip.svg", "steps": 0}\n\n{"name": "A", "clipart": "pip.svg"}\n',
     3, "duplicate name 'A' (first on line 1)"),
    ("yaml", "jobs:\n  - name: a\n    clipart: pip.svg\n  - name: b\n    clipart: pip.svg\n    frams: 4\n",
     4, "unknown option 'frams'"),
    ("yaml", "- {name: a, clipart: pip.svg, frames: many}\n", 1, "invalid int value: 'many'"),
    ("jsonl", '{"name": "../up", "clipart": "pip.svg"}\n', 1, "not safe as a folder name"),
    ("csv", "name,clipart,deformer\nx,pip.svg,rubber\n", 2, "invalid choice: 'rubber'"),
    ("csv", "name,clipart,no_temporal\nx,pip.svg,maybe\n", 2, "is a flag"),
    ("csv", "name,clipart,guidance\nx,pip.svg,target\n", 2, "needs --target"),
    ("csv", "name,clipart,out\nx,pip.svg,/tmp/elsewhere\n", 2, "cannot be set in a jobs file"),
    ("jsonl", '{"name": "x", "clipart": "missing.svg"}\n', 1, "clipart not found"),
    ("jsonl", '{"name": "x", "clipart": "pip.svg"\n', 1, "not valid JSON"),
])
def test_invalid_jobs_file_exits_2_naming_the_line(tmp_path, capsys, fmt, text, line, needle):
    folder = job_folder(tmp_path)
    jobs = folder / f"jobs.{fmt}"
    jobs.write_text(text)
    out = tmp_path / "out"
    assert main(["batch", str(jobs), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"jobs.{fmt} line {line}: " in err and needle in err, err
    assert "Traceback" not in err and not out.exists()  # nothing ran, nothing was written


def test_skip_invalid_runs_the_valid_jobs(tmp_path):
    folder = job_folder(tmp_path)
    jobs = folder / "jobs.jsonl"
    jobs.write_text('{"name": "ok", "clipart": "pip.svg", "guidance": "keyframes", "keyframes": '
                    '"pip_cheer_keyframes.json", "frames": 4, "size": 32, "steps": 0}\n{"name": "bad", "clipart": 3}\n')
    out = tmp_path / "out"
    out.mkdir()
    (out / "ok").symlink_to(tmp_path / "elsewhere", target_is_directory=True)
    argv = ["batch", str(jobs), "--out", str(out), "--skip-invalid", "--no-progress"]
    assert main(argv) == 1
    assert "outside the output folder" in summary(out)["ok"]["error"]  # a link out of DIR is not followed
    assert not (tmp_path / "elsewhere").exists()
    (out / "ok").unlink()
    assert main(argv) == 1
    rows = summary(out)
    assert rows["ok"]["status"] == "done" and (out / "ok" / "animation.gif").is_file()
    assert rows["bad"]["status"] == "failed" and "line 2" in rows["bad"]["error"]


def test_job_interrupted_before_its_first_checkpoint_starts_afresh(tmp_path, monkeypatch):
    folder = job_folder(tmp_path)
    jobs = write_csv(folder / "jobs.csv", [{"name": "early", "clipart": "pip.svg", **TINY, "steps": 1}])
    out = tmp_path / "out"

    def interrupted(self):
        raise KeyboardInterrupt

    monkeypatch.setattr(Trainer, "train_step", interrupted)
    argv = ["batch", str(jobs), "--out", str(out), "--device", "cpu", "--no-progress"]
    assert main(argv) == 130
    assert (out / "early" / "config.yaml").is_file() and not (out / "early" / "checkpoint.pt").exists()
    monkeypatch.undo()
    assert main(argv) == 0
    record = json.loads((out / "early" / "batch_job.json").read_text())
    assert not record["resumed"] and record["attempt"] == 2 and record["steps"] == 1


def test_jobs_with_built_in_motions(tmp_path):
    presets = pytest.importorskip("flexiclip.motion.presets", reason="built-in motions not in this version")
    motion = "sway" if "sway" in presets.available_motions() else sorted(presets.available_motions())[0]
    folder = job_folder(tmp_path)
    girl = example_path("cliparts/girl.svg")
    shutil.copy(girl, folder / "girl.svg")
    shutil.copy(girl.with_name("girl_rig.json"), folder / "girl_rig.json")
    small = {"frames": 4, "size": 32, "steps": 2}
    jobs = folder / "jobs.yaml"
    jobs.write_text(f"- {{name: girl-{motion}, clipart: girl.svg, motion: {motion}, cycles: 1, amplitude: 0.5,"
                    " frames: 4, size: 32, steps: 2}\n"
                    "- {name: typo, clipart: girl.svg, motion: swey, frames: 4}\n"
                    "- {name: evil, clipart: hostile.svg, motion: " + motion + ", frames: 4, size: 32, steps: 2}\n")
    good, bad = validate_jobs(read_jobs_file(jobs), JobSchema(add_animate_arguments), jobs, tmp_path / "out")
    assert [j.name for j in good] == [f"girl-{motion}", "evil"] and good[0].args.motion == motion
    assert [b.line for b in bad] == [2] and "unknown motion 'swey'" in bad[0].reason
    out = tmp_path / "out"
    assert main(["batch", str(jobs), "--out", str(out), "--skip-invalid", "--device", "cpu", "--no-progress"]) == 1
    rows = summary(out)
    run = out / f"girl-{motion}"
    assert rows[f"girl-{motion}"]["status"] == "done" and int(rows[f"girl-{motion}"]["steps"]) == small["steps"]
    assert (run / "animation.gif").is_file() and (run / "keyframes.json").is_file()
    assert rows["evil"]["status"] == "failed" and rows["typo"]["status"] == "failed"


def test_job_columns_are_animate_options_and_follow_its_parser(tmp_path):
    animate = next(a for a in build_parser()._subparsers._group_actions[0].choices.items() if a[0] == "animate")[1]
    dests = {a.dest for a in animate._actions if a.option_strings} - {"help"}
    schema = JobSchema(add_animate_arguments)
    assert set(schema.options) == dests - {"out", "resume", "overwrite", "no_progress", "threads"}

    def with_new_option(p):  # an option added to `animate` later is a job column at once, typed
        add_animate_arguments(p)
        p.add_argument("--wobble", type=float, default=1.0)

    folder = job_folder(tmp_path)
    jobs = folder / "jobs.yaml"
    jobs.write_text("- {name: a, clipart: pip.svg, wobble: 2.5, prompt: '-a dash', no-temporal: true}\n"
                    "- {name: b, clipart: pip.svg, wobble: lots}\n")
    good, bad = validate_jobs(read_jobs_file(jobs), JobSchema(with_new_option), jobs, tmp_path / "out")
    assert good[0].args.wobble == 2.5 and good[0].args.prompt == "-a dash" and good[0].args.no_temporal
    assert good[0].args.clipart == folder / "pip.svg"  # resolved against the jobs file
    assert str(good[0].args.out) == str(tmp_path / "out" / "a")
    assert [(b.line, b.name) for b in bad] == [(2, "b")] and "invalid float value: 'lots'" in bad[0].reason



@pytest.fixture(scope="module")
def ray_batch(local_batch, tmp_path_factory):
    """The same batch on a local 2-CPU Ray (started and shut down by the command), with the
    worker of job 'wave' killed right after its first checkpoint on its first attempt."""
    pytest.importorskip("ray")
    jobs, _, _ = local_batch
    out = tmp_path_factory.mktemp("ray") / "out"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("FLEXICLIP_BATCH_CRASH_ONCE", "wave")
        code = main(["batch", str(jobs), "--out", str(out), "--executor", "ray", "--workers", "2",
                     "--device", "cpu", "--cpus-per-job", "1", "--max-retries", "1", "--no-progress"])
    import ray

    assert not ray.is_initialized()  # the command shut its Ray down
    return out, code


@pytest.mark.slow
def test_ray_executor_gives_the_same_summary(local_batch, ray_batch):
    _, local_out, _ = local_batch
    out, code = ray_batch
    assert code == 1
    local, remote = summary(local_out), summary(out)
    assert list(remote) == list(local)
    for name in local:
        for key in ("status", "steps", "error", "MV", "TC", "GD", "DS", "AE"):
            assert remote[name][key] == local[name][key], (name, key)
    assert (out / "wave-seed1" / "animation.gif").is_file()


@pytest.mark.slow
def test_ray_worker_killed_mid_job_is_retried(local_batch, ray_batch):
    _, local_out, _ = local_batch
    out, _ = ray_batch
    assert summary(out)["wave"]["status"] == "done"
    record = json.loads((out / "wave" / "batch_job.json").read_text())
    assert (out / "wave" / ".crashed_once").exists()  # the first attempt's process did die
    assert record["attempt"] == 2 and record["resumed"] and record["status"] == "done"
    assert json.loads((out / "wave-seed1" / "batch_job.json").read_text())["attempt"] == 1
    traj = [json.loads((o / "wave" / "trajectories.json").read_text())["keypoints"] for o in (local_out, out)]
    assert traj[0] == traj[1]  # resumed after the kill = the uninterrupted local run
