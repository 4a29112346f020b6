"""url_id: the id a ``url(#id)`` reference names, read as resvg reads a clip-path reference."""

from __future__ import annotations

import pytest

from flexiclip.svg.resvg_render import render_svg_string
from flexiclip.svg.style import url_id


@pytest.mark.parametrize(("value", "expected"), [
    ("url(#a)", "a"), (" url( #a ) ", "a"), ("url('#a')", "a"), ('url("#a")', "a"), ("URL(#a)", "a"),
    ("url(#a) #ff0000", "a"),  # a paint's fallback colour after it
    ("url('#Xab-1X')", "Xab-1X"),
    ("url(a)", None), ("url()", None), ("url(#)", None), ("#a", None), ("inset(#a)", None), ("circle(a)", None),
    ("none", None), ("", None), (None, None), ("url(#a", None)])
def test_url_id(value: str | None, expected: str | None) -> None:
    assert url_id(value) == expected


CLIPPED = ('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 20 10" width="20" height="10"><defs>'
           '<clipPath id="{id}"><rect x="0" y="0" width="10" height="10"/></clipPath></defs>'
           '<rect x="0" y="0" width="20" height="10" fill="#f00" clip-path="{ref}"/></svg>')


@pytest.mark.parametrize(("element_id", "ref"), [
    ("c", "url(#c)"), ("c", "url(c)"), ("c", "url( #c )"), ("c", "url('#c')"), ("Xc", "url(#Xc)"),
    ("cX", "url('#cX')"), ("le(c", "circle(c)"), ("c", "url(#c) ")])
def test_url_id_names_a_clip_exactly_when_resvg_clips(element_id: str, ref: str) -> None:
    """The right half is clipped away by resvg exactly when ``url_id`` names the clip path's id."""
    image = render_svg_string(CLIPPED.format(id=element_id, ref=ref), 20, 10)
    assert image[5, 2, 3] > 0.99  # the left half is always drawn
    assert (image[5, 15, 3] == 0) == (url_id(ref) == element_id)
