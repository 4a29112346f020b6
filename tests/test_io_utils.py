"""Outputs stay inside the output folder and are written atomically."""

from __future__ import annotations

import threading
import time

import pytest

from flexiclip.errors import InputError
from flexiclip.io_utils import atomic_write, atomic_write_text, inside, run_concurrently


def test_inside_refuses_escapes(tmp_path):
    assert inside(tmp_path, "frames/a.png") == (tmp_path / "frames" / "a.png").resolve()
    for bad in ("../x", "/etc/passwd", "frames/../../x"):
        with pytest.raises(InputError, match="outside the output folder"):
            inside(tmp_path, bad)


def test_failed_write_keeps_the_earlier_file(tmp_path):
    target = tmp_path / "out.txt"
    atomic_write_text(target, "first")

    def broken(p):
        p.write_text("half")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError):
        atomic_write(target, broken)
    assert target.read_text() == "first"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]  # no temp files left


def test_numpy_savez_keeps_the_name(tmp_path):
    import numpy as np

    target = tmp_path / "m.npz"
    atomic_write(target, lambda p: np.savez(p, a=np.arange(3)))
    assert np.load(target)["a"].tolist() == [0, 1, 2]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.npz"]


def test_run_concurrently_overlaps_keeps_order_and_finishes_every_task(tmp_path):
    started = threading.Barrier(2, timeout=5)  # both tasks must be running at the same time

    def slow(name: str, value: int) -> int:
        started.wait()
        time.sleep(0.05)
        atomic_write_text(tmp_path / name, str(value))
        return value

    assert run_concurrently(lambda: slow("a", 1), lambda: slow("b", 2)) == [1, 2]

    def fails() -> None:
        raise ValueError("the first writer failed")

    with pytest.raises(ValueError, match="first writer"):
        run_concurrently(fails, lambda: (time.sleep(0.1), atomic_write_text(tmp_path / "late", "x")))
    assert (tmp_path / "late").read_text() == "x"  # the other writer was not cut short
    assert run_concurrently(lambda: 3) == [3]
