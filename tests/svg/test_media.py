"""``@media`` blocks are decided for a light screen at the document's size, the same for resvg and the parser."""

from __future__ import annotations

import numpy as np
import pytest

from flexiclip.svg.document import parse_svg_document
from flexiclip.svg.media import media_matches, resolve_media


@pytest.mark.parametrize("query, holds", [
    ("screen", True), ("all", True), ("print", False), ("not print", True), ("only screen", True),
    ("(prefers-color-scheme: dark)", False), ("(prefers-color-scheme: light)", True),
    ("screen and (prefers-color-scheme: dark)", False), ("print, (prefers-color-scheme: light)", True),
    ("(min-width: 100px)", True), ("(min-width: 201px)", False), ("(max-width: 10em)", False),
    ("(max-height: 100px)", True), ("(orientation: landscape)", True), ("(orientation: portrait)", False),
    ("(hover: hover)", False), ("((", False),
])
def test_media_queries_on_a_200_by_100_light_screen(query: str, holds: bool) -> None:
    assert media_matches(query, 200.0, 100.0) is holds


def test_blocks_unwrapped_or_removed_nested_too() -> None:
    css = "a{x:1} @media screen { b{x:2} @media print { c{x:3} } } @media (prefers-color-scheme: dark){d{x:4}} e{x:5}"
    out = resolve_media(css, 64, 64)
    assert "b{x:2}" in out and "a{x:1}" in out and "e{x:5}" in out
    assert "c{x:3}" not in out and "d{x:4}" not in out and "@media" not in out


def test_dark_mode_rule_not_applied_and_texture_agrees() -> None:
    svg = (b'<svg xmlns="http://www.w3.org/2000/svg" width="16" height="16"><style>rect{fill:#000}'
           b'@media (prefers-color-scheme: dark){rect{fill:#fff}} @media (min-width: 8px){circle{fill:#f00}}</style>'
           b'<rect width="8" height="16"/><circle cx="12" cy="8" r="4"/></svg>')
    doc = parse_svg_document(svg, 16, "favicon.svg")
    assert doc.shapes[0].attributes["fill"].lower() in ("#000000", "#000", "black")
    assert doc.shapes[1].attributes["fill"].lower() in ("#ff0000", "#f00", "red")
    tex = doc.source.render(16, 1)
    assert np.allclose(tex[8, 2], [0, 0, 0, 1], atol=0.02)  # resvg: the dark block removed
    assert np.allclose(tex[8, 12], [1, 0, 0, 1], atol=0.02)  # resvg: the matching block unwrapped
