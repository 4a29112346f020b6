"""`--overwrite` replaces a run as a whole, and an interrupted one leaves the old run intact."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from flexiclip.cli import main
from flexiclip.metrics.run_metrics import compute_run_metrics
from flexiclip.train.config_io import load_config
from flexiclip.runs.staging import clean_stale_staging
from flexiclip.train.trainer import Trainer

from tests._support.runs import KEYFRAMES, animate_argv, snapshot


def tiny(out: Path, frames: int, *extra: str, steps: int = 2) -> list[str]:
    return animate_argv(out, *extra, frames=frames, size=32, steps=steps)


def keyframes_run(out: Path, frames: int, *extra: str, steps: int = 2) -> list[str]:
    return tiny(out, frames, "--guidance", "keyframes", "--keyframes", KEYFRAMES, *extra, steps=steps)


def frame_files(run: Path) -> tuple[list[str], list[str]]:
    names = sorted(p.name for p in (run / "frames").iterdir())
    return [n for n in names if n.endswith(".png")], [n for n in names if n.endswith(".svg")]


def staging_beside(out: Path) -> list[str]:
    return sorted(p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}."))


@pytest.fixture(scope="module")
def six(tmp_path_factory) -> Path:
    """A finished 6-frame keyframes run with its metrics, an HQ video, and a user's notes."""
    out = tmp_path_factory.mktemp("six") / "run"
    assert main(keyframes_run(out, 6, "--hq-scale", "1")) == 0
    assert main(["metrics", str(out)]) == 0
    (out / "notes.txt").write_text("my notes\n")
    (out / "refs").mkdir()
    (out / "refs" / "pose.png").write_bytes(b"not really a png")
    return out


@pytest.fixture()
def old_run(six, tmp_path) -> Path:
    out = tmp_path / "run"
    shutil.copytree(six, out)
    return out


def test_overwrite_by_a_shorter_run_of_another_target_leaves_only_the_new_run(old_run, six, tmp_path, capsys):
    target = tmp_path / "target"  # another target: the 6-frame run's own frames as a target video
    target.mkdir()
    for p in sorted((six / "frames").glob("*.png")):
        shutil.copy(p, target / p.name)
    assert main(tiny(old_run, 3, "--guidance", "target", "--target", str(target), "--overwrite")) == 0
    assert "notes.txt" in capsys.readouterr().err  # says which user files it kept
    pngs, svgs = frame_files(old_run)
    assert pngs == ["frame_000.png", "frame_001.png", "frame_002.png"]
    assert svgs == ["frame_000.svg", "frame_001.svg", "frame_002.svg"]
    assert not (old_run / "metrics.json").exists() and not (old_run / "animation_hq.mp4").exists()
    assert load_config(old_run / "config.yaml").guidance == "target"
    # the user's files came along; nothing of the swap is left beside the folder
    assert (old_run / "notes.txt").read_text() == "my notes\n"
    assert (old_run / "refs" / "pose.png").read_bytes() == b"not really a png"
    assert staging_beside(old_run) == []
    assert main(["metrics", str(old_run), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["inputs"]["frames"] == 3


def test_an_interrupted_overwrite_leaves_the_old_run_as_it_was(old_run, monkeypatch, capsys):
    before = snapshot(old_run)
    original, calls = Trainer.train_step, {"n": 0}

    def interrupted(self):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return original(self)

    monkeypatch.setattr(Trainer, "train_step", interrupted)
    assert main(keyframes_run(old_run, 3, "--overwrite")) == 130
    assert snapshot(old_run) == before
    assert staging_beside(old_run) == []


def test_a_failed_overwrite_says_the_old_run_is_kept(old_run, tmp_path, capsys):
    before = snapshot(old_run)
    bad = tmp_path / "bad.gif"
    bad.write_bytes(b"GIF89a broken")
    assert main(tiny(old_run, 3, "--guidance", "target", "--target", str(bad), "--overwrite")) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and err[0].startswith("flexiclip: error:") and "still holds the earlier run" in err[0], err
    assert snapshot(old_run) == before and staging_beside(old_run) == []


def test_sigkill_during_an_overwrite_leaves_the_old_run_readable(old_run):
    before = snapshot(old_run)
    cmd = [sys.executable, "-m", "flexiclip.cli", *keyframes_run(old_run, 3, "--overwrite", steps=100_000)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 300
        while not any(p.stat().st_size > 0 for p in old_run.parent.glob(f".{old_run.name}.tmp-*/log.jsonl")):
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "the overwrite never started optimising"
            time.sleep(0.2)
        os.kill(proc.pid, signal.SIGKILL)  # mid-optimisation, no chance to clean up
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    assert snapshot(old_run) == before
    assert compute_run_metrics(old_run)["inputs"]["frames"] == 6
    assert len(staging_beside(old_run)) == 1  # the killed run's half-written folder ...
    assert clean_stale_staging(old_run) and staging_beside(old_run) == []  # ... which the next run removes
    assert snapshot(old_run) == before


def test_a_kill_between_the_two_renames_is_undone_by_the_next_run(old_run):
    before = snapshot(old_run)
    done = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead = int(done.stdout)  # a pid that has exited
    aside = old_run.parent / f".{old_run.name}.old-{dead}-abcd1234"
    half = old_run.parent / f".{old_run.name}.tmp-{dead}-efgh"
    os.rename(old_run, aside)
    half.mkdir()
    (half / "config.yaml").write_text("half\n")
    clean_stale_staging(old_run)
    assert snapshot(old_run) == before and staging_beside(old_run) == []


def test_a_fresh_run_without_overwrite_still_refuses_an_earlier_run(old_run, capsys):
    before = snapshot(old_run)
    assert main(keyframes_run(old_run, 3)) == 2
    assert "already holds a run" in capsys.readouterr().err
    assert snapshot(old_run) == before


def test_overwrite_refuses_to_replace_the_folder_it_runs_in(old_run, monkeypatch, capsys):
    before = snapshot(old_run)
    monkeypatch.chdir(old_run / "frames")
    assert main(keyframes_run(Path(".."), 3, "--overwrite")) == 2
    assert "holds the current folder" in capsys.readouterr().err
    assert snapshot(old_run) == before
