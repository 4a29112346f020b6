"""CSS colour parsing: rgb() with floats and percentages as resvg reads them."""

from __future__ import annotations

import pytest

from flexiclip.svg.color import parse_color


@pytest.mark.parametrize(("text", "rgba255"), [
    ("rgb(0.8, 127.5, 14.2)", (1, 128, 14, 1.0)),  # resvg's painting/fill/rgb-color-with-floats
    ("rgb(10%, 50%, 0)", (26, 128, 0, 1.0)),
    ("rgba(0, 127, 0, 50%)", (0, 127, 0, 0.5)),
    ("rgb(0 127 0 / 0.25)", (0, 127, 0, 0.25)),
    ("RGB(300, -5, 1e2)", (255, 0, 100, 1.0)),
    ("rgba(0, 127, 0, 2)", (0, 127, 0, 1.0)),
    ("#0f0", (0, 255, 0, 1.0)),
    ("hsl(120, 100%, 25%)", (0, 127, 0, 1.0)),
    ("green", (0, 128, 0, 1.0)),
])
def test_colours(text: str, rgba255: tuple[int, int, int, float]) -> None:
    got = parse_color(text)
    assert got is not None
    assert [round(c * 255) for c in got[:3]] == list(rgba255[:3])
    assert got[3] == pytest.approx(rgba255[3])


@pytest.mark.parametrize("text", ["rgb(1, 2)", "rgb(a, b, c)", "rgb(1, 2, 3, 4, 5)", "nocolour", "#12", None])
def test_not_colours(text: str | None) -> None:
    assert parse_color(text) is None
