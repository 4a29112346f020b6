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
