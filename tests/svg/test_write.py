"""``path_data``: the ``d`` strings of the exported frames."""

from __future__ import annotations

import numpy as np
import pytest

from flexiclip.svg.shape import COMMAND_POINTS
from flexiclip.svg.write import path_data


def _numbers(d: str) -> tuple[str, list[float]]:
    tokens = d.split()
    return "".join(t for t in tokens if t.isalpha()), [float(t) for t in tokens if not t.isalpha()]


@pytest.mark.parametrize("precision", [0, 1, 3, 5])
def test_path_data_reads_back_its_points(precision: int) -> None:
    rng = np.random.default_rng(precision)
    commands = "MLQCLZ"
    n = sum(COMMAND_POINTS[c] for c in commands)
    pts = rng.normal(scale=300.0, size=(n, 2))
    pts[1] = [120.0, -100.0]  # integral values keep their zeros before the point
    d = path_data(commands, pts, precision)
    letters, values = _numbers(d)
    assert letters == commands
    np.testing.assert_allclose(values, pts.ravel(), rtol=0, atol=0.5 * 10.0 ** -precision + 1e-9)
    assert "120" in d.split() and "-100" in d.split()


def test_path_data_writes_short_numbers() -> None:
    pts = np.array([[1.5, 2.0], [-0.0001, 0.25], [3.14159, -2.5]])
    assert path_data("MLL", pts, 3) == "M 1.5 2 L 0 0.25 L 3.142 -2.5"
    assert path_data("MLL", pts, 0) == "M 2 2 L 0 0 L 3 -2"


def test_path_data_refuses_a_wrong_point_count() -> None:
    with pytest.raises(ValueError, match="need 2 points"):
        path_data("ML", np.zeros((3, 2)))
