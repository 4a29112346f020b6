"""Documents the loader rewrites (``<use>`` inlined, embedded images re-encoded) still draw as resvg draws the original.

Each case is a small SVG of a kind that resvg's test suite showed drawn wrong; the
texture of the loaded document is compared with resvg's render of the original.
"""

from __future__ import annotations

import base64
import gzip
import urllib.parse

import pytest

from flexiclip.metrics.svg_fidelity import mae_255, reference_render
from flexiclip.svg.document import parse_svg_document

NS = 'xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink"'
SIZE = 64
#: Mean |Δ| (1/255) allowed between the loaded texture and resvg's render of the original.
TOL = 0.5
INNER = (f'<svg {NS} viewBox="0 0 20 20"><rect width="20" height="20" rx="5" fill="#00f"/>'
         '<rect x="2" y="2" width="16" height="8" fill="#0f0"/></svg>')


def difference(svg: str) -> float:
    doc = parse_svg_document(svg.encode(), SIZE, "case.svg")
    ours = doc.source.render(SIZE, 1)
    ref = reference_render(svg.encode(), SIZE)
    assert ref[..., 3].max() > 0.5  # the case draws something
    return mae_255(ours, ref)


def b64(data: bytes) -> str:
    return base64.b64encode(data).decode()


@pytest.mark.parametrize("uri", [
    "data:image/svg+xml;base64," + b64(INNER.encode()),
    "data:;base64," + b64(INNER.encode()),  # no MIME type: the content is sniffed
    "data:image/svg+xml;base64," + b64(gzip.compress(INNER.encode())),  # svgz
    "data:image/svg+xml," + urllib.parse.quote(INNER),  # percent-encoded text
], ids=["svg", "no-mime", "svgz", "text"])
def test_embedded_svg_image(uri: str) -> None:
    svg = (f'<svg {NS} viewBox="0 0 80 80"><image x="8" y="16" width="64" height="48" '
           f'preserveAspectRatio="xMaxYMid meet" xlink:href="{uri}"/></svg>')
    assert difference(svg) < TOL


def test_embedded_jpeg_without_mime_type() -> None:
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.new("RGB", (8, 8), (250, 120, 10)).save(buf, "JPEG")
    uri = "data:;base64," + b64(buf.getvalue())
    svg = f'<svg {NS} viewBox="0 0 10 10"><image width="10" height="10" href="{uri}"/></svg>'
    assert difference(svg) < TOL


SYMBOL = ('<symbol id="s" viewBox="0 0 20 10" preserveAspectRatio="{par}">'
          '<rect x="-5" y="0" width="30" height="10" fill="#c30"/><circle cx="10" cy="5" r="4" fill="#03c"/></symbol>')


@pytest.mark.parametrize("par", ["xMidYMid meet", "xMinYMax meet", "xMaxYMin slice", "none"])
def test_symbol_viewport_sized_by_use(par: str) -> None:
    svg = (f'<svg {NS} viewBox="0 0 80 80">{SYMBOL.format(par=par)}'
           '<use href="#s" x="10" y="20" width="50" height="40"/>'
           '<use href="#s" x="5" y="5" width="16" height="10" transform="rotate(10)"/></svg>')
    assert difference(svg) < TOL
    doc = parse_svg_document(svg.encode(), SIZE, "case.svg")
    circle = doc.shapes[1].points  # the circle of the first <use>, in canvas px (80 user units = 64 px)
    centre = (circle.min(axis=0) + circle.max(axis=0)) / 2 * 80 / SIZE
    from flexiclip.svg.geometry import fit_viewbox

    expected = fit_viewbox((0, 0, 20, 10), 50, 40, par) @ [10.0, 5.0, 1.0]
    assert centre == pytest.approx(expected[:2] + [10.0, 20.0], abs=1e-6)


def test_symbol_without_viewbox_is_clipped_to_the_use_size() -> None:
    svg = (f'<svg {NS} viewBox="0 0 80 80"><symbol id="s"><rect x="10" y="10" width="60" height="60" fill="#0a0"/>'
           '</symbol><use href="#s" width="40" height="40"/></svg>')
    assert difference(svg) < TOL
    tex = parse_svg_document(svg.encode(), SIZE, "case.svg").source.render(SIZE, 1)
    assert tex[20, 20, 3] > 0.99 and tex[50, 50, 3] == 0.0  # inside the 40×40 viewport / outside it


def test_use_of_an_svg_element_takes_the_use_size() -> None:
    svg = (f'<svg {NS} viewBox="0 0 80 80"><defs><svg id="inner" x="10" y="10" width="20" height="20" '
           'viewBox="0 0 10 10"><circle cx="5" cy="5" r="6" fill="#909"/></svg></defs>'
           '<use href="#inner" width="50" height="30"/><use href="#inner" x="40" y="40"/></svg>')
    assert difference(svg) < TOL


@pytest.mark.parametrize("case", [
    '<defs><path id="p" stroke="context-fill" fill="context-stroke" stroke-width="4" d="M40 8 L70 70 L10 70 Z"/>'
    '</defs><use href="#p" stroke="green" fill="blue"/>',
    '<defs><rect id="r" x="10" y="10" width="60" height="60" fill="context-stroke" stroke="context-fill" '
    'stroke-width="5"/></defs><use id="u2" href="#r" stroke="context-stroke" fill="context-fill"/>'
    '<use href="#u2" stroke="#0a0" style="fill: #33c"/>',  # through two <use>, one in style=
    '<defs><rect id="r" x="10" y="10" width="60" height="60" fill="context-fill"/></defs>'
    '<g fill="orange"><use href="#r"/></g>',  # the <use> inherits its paint
    '<defs><rect id="r" x="10" y="10" width="60" height="60" fill="context-fill" stroke="black"/></defs>'
    '<use id="u" href="#r" fill="context-fill"/>',  # no context element: nothing
], ids=["in-use", "nested-use", "inherited", "no-context"])
def test_context_paint_in_use(case: str) -> None:
    svg = f'<svg {NS} viewBox="0 0 80 80">{case}</svg>'
    assert difference(svg) < TOL
