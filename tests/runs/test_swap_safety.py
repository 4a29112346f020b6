"""The ``--overwrite`` swap never loses both runs, whatever fails or is killed, and spares a live run.

Failures are injected at each step of :func:`~flexiclip.runs.staging.swap_in` (its two renames,
the rename back, the removal of the old run); kills are real SIGKILLs of a child process at the
same steps, after which the next run's :func:`~flexiclip.runs.staging.clean_stale_staging`
tidies up. Either the old run or the new one must then be in ``--out``, whole.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from flexiclip.runs import staging as staging_module
from flexiclip.runs.staging import clean_stale_staging, invalidate_derived, remove_run_outputs, staged_replacement

from tests._support.cliparts import REPO
from tests._support.runs import KEYFRAMES, animate_argv, snapshot

OLD = {"config.yaml": "old run\n", "frames/frame_000.png": "old frame 0", "frames/frame_001.png": "old frame 1",
       "animation.gif": "old gif"}
NEW = {"config.yaml": "new run\n", "frames/frame_000.png": "new frame 0", "animation.gif": "new gif"}
USER = {"notes.txt": "my notes\n"}  # not FlexiClip's: carried into the new run


def write_files(folder: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text(text)


def as_text(files: dict[str, bytes]) -> dict[str, str]:
    return {k: v.decode() for k, v in files.items()}


def beside(out: Path) -> list[str]:
    return sorted(p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}."))


def old_or_new_whole(out: Path) -> str:
    """``"old"`` or ``"new"``: which run ``out`` holds, whole (fails if neither)."""
    assert out.is_dir(), "both runs are lost"
    got = as_text(snapshot(out))
    if got == {**OLD, **USER}:
        return "old"
    assert got == {**NEW, **USER}, got
    return "new"


@pytest.fixture()
def out(tmp_path) -> Path:
    run = tmp_path / "run"
    write_files(run, {**OLD, **USER})
    return run


def failing_at(step: int, real=os.rename):
    calls = {"n": 0}

    def rename(src, dst):
        calls["n"] += 1
        if calls["n"] == step:
            raise OSError(f"injected failure of rename {step}")
        return real(src, dst)

    return rename


@pytest.mark.parametrize("step", [1, 2])
def test_a_failed_rename_in_the_swap_keeps_the_old_run(out, monkeypatch, step) -> None:
    monkeypatch.setattr(os, "rename", failing_at(step))
    monkeypatch.setattr(os, "replace", failing_at(step, os.replace))
    with pytest.raises(OSError, match="injected"):
        with staged_replacement(out) as run:
            write_files(run.path, NEW)
    monkeypatch.undo()
    assert old_or_new_whole(out) == "old" and beside(out) == []


def test_a_failure_after_the_new_run_is_in_keeps_the_new_run(out, monkeypatch) -> None:
    def no_removal(path: Path) -> None:
        raise OSError("injected failure removing the old run")

    monkeypatch.setattr(staging_module, "_remove", no_removal)
    with pytest.raises(OSError, match="injected"):
        with staged_replacement(out) as run:
            write_files(run.path, NEW)
    monkeypatch.undo()
    assert old_or_new_whole(out) == "new"
    assert len(beside(out)) == 1  # the old run left aside ...
    assert clean_stale_staging(out) == [] and len(beside(out)) == 1  # ... kept while its process lives


def test_a_failing_rename_back_still_leaves_the_old_run_recoverable(out, monkeypatch) -> None:
    """The new run cannot be renamed in, nor the old one back: the next run restores it."""
    real = os.rename
    calls = {"n": 0}

    def rename(src, dst):
        calls["n"] += 1
        if calls["n"] >= 2:
            raise OSError("injected failure of every rename after the first")
        return real(src, dst)

    monkeypatch.setattr(os, "rename", rename)
    with pytest.raises(OSError, match="injected"):
        with staged_replacement(out) as run:
            write_files(run.path, NEW)
    monkeypatch.undo()
    assert not out.exists() and len(beside(out)) == 1  # the old run is aside, under this (live) pid
    aside = out.parent / beside(out)[0]
    dead = dead_pid()
    aside.rename(out.parent / aside.name.replace(f"-{os.getpid()}-", f"-{dead}-"))  # as if the process had died
    clean_stale_staging(out)
    assert old_or_new_whole(out) == "old" and beside(out) == []


def dead_pid() -> int:
    done = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True,
                          check=True)
    return int(done.stdout)


#: A child that swaps a new run into argv[1] and SIGKILLs itself at one point of the swap (argv[2]):
#: ``before-N`` / ``after-N`` the N-th rename, ``removing`` halfway through deleting the old run.
KILLED_SWAP = textwrap.dedent("""
    import os, shutil, signal, sys
    from pathlib import Path
    from flexiclip.runs.staging import staged_replacement

    out, point = Path(sys.argv[1]), sys.argv[2]
    real_rename, real_unlink, calls = os.rename, os.unlink, {"rename": 0, "unlink": 0}

    def die():
        os.kill(os.getpid(), signal.SIGKILL)

    def rename(src, dst):
        calls["rename"] += 1
        if point == f"before-{calls['rename']}":
            die()
        real_rename(src, dst)
        if point == f"after-{calls['rename']}":
            die()

    def unlink(path, *a, **k):
        calls["unlink"] += 1
        if point == "removing" and calls["unlink"] == 2:
            die()
        real_unlink(path, *a, **k)

    with staged_replacement(out) as run:
        for name, text in {new!r}.items():
            (run.path / name).parent.mkdir(parents=True, exist_ok=True)
            (run.path / name).write_text(text)
        os.rename, os.unlink = rename, unlink
    os.rename, os.unlink = real_rename, real_unlink
    print("swapped")
""").replace("{new!r}", repr(NEW))


@pytest.mark.parametrize("point,expected", [("before-1", "old"), ("after-1", "old"), ("after-2", "new"),
                                            ("removing", "new"), ("none", "new")])
def test_a_sigkill_anywhere_in_the_swap_leaves_one_run_whole(out, point, expected) -> None:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO / "src"), str(REPO)])}
    done = subprocess.run([sys.executable, "-c", KILLED_SWAP, str(out), point], capture_output=True, text=True,
                          env=env, timeout=120)
    if point == "none":
        assert done.returncode == 0 and done.stdout.strip() == "swapped", done.stderr
    else:
        assert done.returncode == -signal.SIGKILL, (done.returncode, done.stderr)
    clean_stale_staging(out)  # what the next run into --out does first
    assert old_or_new_whole(out) == expected and beside(out) == []


def test_cleanup_spares_the_staging_of_a_live_process_and_removes_a_dead_ones(out) -> None:
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        live = out.parent / f".{out.name}.tmp-{sleeper.pid}-live1234"
        dead = out.parent / f".{out.name}.tmp-{dead_pid()}-dead5678"
        for folder in (live, dead):
            write_files(folder, NEW)
        assert clean_stale_staging(out) == [dead.resolve()]
        assert as_text(snapshot(live)) == NEW and not dead.exists()
        assert old_or_new_whole(out) == "old"
    finally:
        sleeper.kill()
        sleeper.wait()


def test_two_interleaved_overwrites_the_later_swap_wins_whole(out) -> None:
    with staged_replacement(out) as first:
        write_files(first.path, {"config.yaml": "first\n"})
        with staged_replacement(out) as second:  # starts while the first is writing: must not delete it
            assert first.path.is_dir()
            write_files(second.path, NEW)
        assert old_or_new_whole(out) == "new"
        assert first.path.is_dir() and (first.path / "config.yaml").read_text() == "first\n"
        write_files(first.path, {k: v for k, v in NEW.items() if k != "config.yaml"})
    got = as_text(snapshot(out))
    assert got == {**NEW, "config.yaml": "first\n", **USER} and beside(out) == []


def test_a_concurrent_overwrite_run_spares_the_live_runs_staging(out) -> None:
    """Two real `animate --overwrite` processes into one earlier run: the second finishes while the
    first is still optimising; the first's staging survives it, and the folder holds one run whole."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO / "src"), str(REPO)])}
    cli = [sys.executable, "-m", "flexiclip.cli"]
    slow = animate_argv(out, "--guidance", "keyframes", "--keyframes", KEYFRAMES, "--overwrite",
                        "--plateau-patience", "0", frames=3, size=32, steps=100_000)
    proc = subprocess.Popen(cli + slow, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    try:
        deadline = time.monotonic() + 300
        pattern = f".{out.name}.tmp-{proc.pid}-*"
        while not any(p.stat().st_size > 0 for p in out.parent.glob(f"{pattern}/log.jsonl")):
            assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
            assert time.monotonic() < deadline, "the first run never started optimising"
            time.sleep(0.2)
        live = next(out.parent.glob(pattern))
        fast = animate_argv(out, "--guidance", "keyframes", "--keyframes", KEYFRAMES, "--overwrite",
                            frames=4, size=32, steps=2)
        done = subprocess.run(cli + fast, capture_output=True, text=True, env=env, timeout=300)
        assert done.returncode == 0, done.stderr
        assert live.is_dir() and (live / "log.jsonl").stat().st_size > 0  # the live run's staging survived
        assert proc.poll() is None  # and it is still running
        won = snapshot(out)
        assert sorted(n for n in won if n.startswith("frames/") and n.endswith(".png")) == [
            f"frames/frame_{i:03d}.png" for i in range(4)]
        proc.send_signal(signal.SIGINT)  # the first run is stopped: its staging goes, the second run stays
        assert proc.wait(timeout=300) == 130  # a loaded machine finishes its step first
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        if proc.stderr:
            proc.stderr.close()
    assert snapshot(out) == won and beside(out) == []
    assert (out / "notes.txt").read_text() == USER["notes.txt"]


# --- the building blocks (each of these killed a surviving mutant of benchmarks/mutation.py) ---


def test_removing_run_outputs_keeps_user_files_prepared_files_and_what_a_symlink_points_to(tmp_path) -> None:
    run = tmp_path / "run"
    write_files(run, {**OLD, **USER, "rig.json": "{}", "metrics.json": "{}"})
    users_frames = tmp_path / "elsewhere"
    write_files(users_frames, {"keep.png": "mine"})
    shutil.rmtree(run / "frames")
    os.symlink(users_frames, run / "frames")  # a run-output name that is a link to the user's folder
    gone = remove_run_outputs(run)
    assert gone == ["animation.gif", "config.yaml", "frames", "metrics.json"]
    assert sorted(p.name for p in run.iterdir()) == ["notes.txt", "rig.json"]
    assert (users_frames / "keep.png").read_text() == "mine"  # the link went, not what it points to
    assert remove_run_outputs(tmp_path / "nothing") == []
    write_files(run, {"metrics.json": "{}", "config.yaml": "x"})
    assert invalidate_derived(run) == ["metrics.json"] and sorted(p.name for p in run.iterdir()) == [
        "config.yaml", "notes.txt", "rig.json"]


def test_an_overwrite_into_a_missing_folder_just_moves_the_new_run_in(tmp_path) -> None:
    out = tmp_path / "fresh"
    with staged_replacement(out) as run:
        write_files(run.path, NEW)
    assert as_text(snapshot(out)) == NEW and beside(out) == [] and run.carried == []


def test_user_links_and_folders_are_carried_as_they_were_and_copied_across_devices(out, monkeypatch) -> None:
    write_files(out, {"refs/a.png": "ref a"})
    os.symlink("refs/a.png", out / "latest.png")  # a user's relative link
    os.symlink("a.png", out / "refs" / "same.png")  # and one inside a user's folder

    def no_hard_links(src, dst, **kw):
        raise OSError("cross-device link")

    monkeypatch.setattr(os, "link", no_hard_links)  # another file system: copies instead
    with staged_replacement(out) as run:
        write_files(run.path, NEW)
    assert sorted(run.carried) == ["latest.png", "notes.txt", "refs"]
    assert os.readlink(out / "latest.png") == "refs/a.png" and os.readlink(out / "refs" / "same.png") == "a.png"
    assert (out / "latest.png").read_text() == "ref a" and (out / "notes.txt").read_text() == USER["notes.txt"]


def test_cleanup_reads_the_pid_after_the_last_kind_marker_and_signals_nothing(tmp_path, monkeypatch) -> None:
    out = tmp_path / "a.tmp-1"  # a run folder whose own name looks like a staging name
    write_files(out, OLD)
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        live = out.parent / f".{out.name}.tmp-{sleeper.pid}-live"
        write_files(live, NEW)
        assert clean_stale_staging(out) == [] and live.is_dir()  # pid 1 is not the owner: the sleeper is
        with pytest.raises(subprocess.TimeoutExpired):  # asking whether it lives does not signal it
            sleeper.wait(timeout=1.0)
        dead = out.parent / f".{out.name}.tmp-{dead_pid()}-dead"
        write_files(dead, NEW)
        assert clean_stale_staging(out) == [dead.resolve()] and live.is_dir()  # its pid, not the "1" of the name
        write_files(dead, NEW)

        def not_permitted(pid, sig):
            raise PermissionError("another user's process")

        monkeypatch.setattr(os, "kill", not_permitted)  # another user's live process: left alone
        assert clean_stale_staging(out) == [] and dead.is_dir()
        monkeypatch.undo()
    finally:
        sleeper.kill()
        sleeper.wait()
