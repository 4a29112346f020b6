"""Outputs stay inside the output folder and are written atomically."""

from __future__ import annotations

import pytest

from flexiclip.errors import InputError
from flexiclip.io_utils import atomic_write, atomic_write_text, inside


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
