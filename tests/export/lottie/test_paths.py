"""SVG commands → Lottie Bezier subpaths reproduce the SVG curves exactly."""

from __future__ import annotations

import numpy as np
import pytest

from flexiclip.svg.shape import COMMAND_POINTS
from flexiclip.svg.geometry import ellipse_commands, path_commands
from flexiclip.export.lottie.paths import bezier_topology

T = np.linspace(0.0, 1.0, 11)[:, None]


def line(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The straight segment a→b as a cubic with both handles on its ends (a Lottie corner)."""
    return ((1 - T) ** 3 + 3 * (1 - T) ** 2 * T) * a + (3 * (1 - T) * T**2 + T**3) * b


def svg_segments(commands: str, pts: np.ndarray) -> list[np.ndarray]:
    """Samples ``(11, 2)`` of every drawn SVG segment (closing lines included)."""
    out, i, cur, start = [], 0, None, None
    for c in commands:
        p = pts[i : i + COMMAND_POINTS[c]]
        if c == "M":
            cur = start = p[0]
        elif c == "L":
            out.append(line(cur, p[0]))
            cur = p[0]
        elif c == "Q":
            out.append((1 - T) ** 2 * cur + 2 * (1 - T) * T * p[0] + T**2 * p[1])
            cur = p[1]
        elif c == "C":
            out.append((1 - T) ** 3 * cur + 3 * (1 - T) ** 2 * T * p[0] + 3 * (1 - T) * T**2 * p[1] + T**3 * p[2])
            cur = p[2]
        elif c == "Z":
            if np.abs(cur - start).max() > 1e-9:
                out.append(line(cur, start))
            cur = start
        i += COMMAND_POINTS[c]
    return out


def lottie_segments(commands: str, pts: np.ndarray) -> list[np.ndarray]:
    """Samples of every cubic segment of the Lottie subpaths (closing segment included)."""
    out = []
    for sub in bezier_topology(commands, pts):
        v, tin, tout = sub.evaluate(pts)
        n = len(v)
        for j in range(n if sub.closed else n - 1):
            a, b = v[j], v[(j + 1) % n]
            c1, c2 = a + tout[j], b + tin[(j + 1) % n]
            out.append((1 - T) ** 3 * a + 3 * (1 - T) ** 2 * T * c1 + 3 * (1 - T) * T**2 * c2 + T**3 * b)
    return out


@pytest.mark.parametrize("d", [
    "M 10 10 L 50 12 Q 80 40 60 70 C 40 90 20 80 12 50 Z",           # lines, quadratic, cubic, closing line
    "M 0 0 C 10 -10 30 -10 40 0 C 30 10 10 10 0 0 Z",                 # closing curve ending on the start
    "M 5 5 L 20 5 L 20 20 M 40 40 Q 50 30 60 40 Z M 70 70 L 80 80",   # several open and closed subpaths
    "M 10 10 A 20 10 30 1 1 50 40 Z",                                 # an arc (arrives as cubics)
])
def test_lottie_subpaths_trace_the_svg_curves(d: str) -> None:
    commands, pts = path_commands(d)
    pts = np.asarray(pts, dtype=np.float64)
    want, got = svg_segments(commands, pts), lottie_segments(commands, pts)
    assert len(want) == len(got)
    for w, g in zip(want, got):
        np.testing.assert_allclose(g, w, atol=1e-9)


def test_closing_curve_merges_its_end_vertex() -> None:
    commands, pts = ellipse_commands(0.0, 0.0, 10.0, 5.0)
    subs = bezier_topology(commands, np.asarray(pts, dtype=np.float64))
    assert len(subs) == 1 and subs[0].closed
    assert len(subs[0].vertex) == commands.count("C")  # the end point is the start vertex
    assert np.all(subs[0].in_weight == 1.0) and np.all(subs[0].out_weight == 1.0)


def test_moved_points_move_vertices_and_turn_tangents() -> None:
    commands, pts = path_commands("M 0 0 C 10 0 20 10 20 20 L 0 20 Z")
    pts = np.asarray(pts, dtype=np.float64)
    sub = bezier_topology(commands, pts)[0]
    rot = np.array([[0.0, -1.0], [1.0, 0.0]])
    v0, i0, o0 = sub.evaluate(pts)
    v1, i1, o1 = sub.evaluate(pts @ rot.T + [3.0, 4.0])
    np.testing.assert_allclose(v1, v0 @ rot.T + [3.0, 4.0], atol=1e-12)
    np.testing.assert_allclose(i1, i0 @ rot.T, atol=1e-12)  # tangents are relative: rotated, not shifted
    np.testing.assert_allclose(o1, o0 @ rot.T, atol=1e-12)


def test_bad_commands_are_refused() -> None:
    with pytest.raises(ValueError, match="before any M"):
        bezier_topology("LL", np.zeros((2, 2)))
    with pytest.raises(ValueError, match="need 3 points"):
        bezier_topology("MLL", np.zeros((2, 2)))
    with pytest.raises(ValueError, match="unsupported"):
        bezier_topology("MX", np.zeros((1, 2)))
    assert bezier_topology("M", np.zeros((1, 2))) == []  # a lone moveto draws nothing
