"""Removing every reference to a resource outside the document; embedded images checked and kept.

:func:`sanitise` works on a document already refused for DOCTYPE / entities /
external loads / ``<script>`` / ``<foreignObject>`` by
:func:`flexiclip.svg.security.parse_svg_safely`:

- every ``url(...)`` that does not point inside the document (in attributes,
  ``style=`` and ``<style>`` sheets) becomes ``none``; ``@import`` and
  ``@font-face`` rules are dropped; attributes in the SVG namespace
  (``svg:href``) are dropped, as resvg ignores them;
- ``data:`` URIs are kept only on ``<image>`` / ``<feImage>``, only when their
  content is a PNG, JPEG, GIF or WebP image that decodes within
  :data:`MAX_IMAGE_BYTES` and :data:`MAX_IMAGE_PIXELS`, or an SVG document
  (``image/svg+xml``, gzipped or not). A missing MIME type is sniffed from the
  content, as resvg does; a declared non-image type is dropped. An embedded SVG goes through
  :func:`~flexiclip.svg.security.parse_svg_safely` and :func:`sanitise` itself
  (up to :data:`MAX_SVG_NESTING` levels) and is re-embedded as base64; one that
  would be refused as a clipart (an external load, a DOCTYPE) refuses the whole
  file. Everything else is removed.
"""

from __future__ import annotations

import base64
import binascii
import gzip
import io
import logging
import re
import urllib.parse
import xml.etree.ElementTree as ET
import zlib

from flexiclip.svg.names import HREF_KEYS, SVG_NS, XLINK_NS, local_tag

logger = logging.getLogger(__name__)
ET.register_namespace("", SVG_NS)
ET.register_namespace("xlink", XLINK_NS)

#: Largest embedded image, encoded bytes (an embedded SVG: also once decompressed).
MAX_IMAGE_BYTES = 10_000_000
#: Largest embedded image, decoded pixels (width × height).
MAX_IMAGE_PIXELS = 4096 * 4096
#: Embedded SVG images within embedded SVG images, at most this deep.
MAX_SVG_NESTING = 3
_IMAGE_MIME = ("image/png", "image/jpeg", "image/jpg", "image/gif", "image/webp", "image/svg+xml")
_EXTERNAL_URL = re.compile(r"url\(\s*(?!['\"]?\s*#)[^)]*\)", re.IGNORECASE)
_CSS_AT_RULE = re.compile(r"@import[^;]*;|@font-face\s*\{[^}]*\}", re.IGNORECASE)
_DATA_URI = re.compile(r"^\s*data:([\w/+.-]+)?((?:;[\w-]+=[^;,]*)*)(;base64)?,(.*)$", re.IGNORECASE | re.DOTALL)


def _payload(uri: str, name: str) -> tuple[str, bytes] | None:
    """``(mime, bytes)`` of a ``data:`` URI within the size limit, else ``None`` (warned)."""
    m = _DATA_URI.match(uri)
    if m is None:
        logger.warning("%s: %r is not a data: URI; dropped", name, uri[:40])
        return None
    mime, payload = (m.group(1) or "").lower(), m.group(4)
    if mime and mime not in _IMAGE_MIME:
        logger.warning("%s: embedded data of type %r is not an image; dropped", name, mime)
        return None
    if len(payload) > MAX_IMAGE_BYTES * 4 // 3 + 4:
        logger.warning("%s: embedded image over %d MB; dropped", name, MAX_IMAGE_BYTES // 1_000_000)
        return None
    try:
        raw = (base64.b64decode(re.sub(r"\s+", "", payload), validate=True) if m.group(3)
               else urllib.parse.unquote_to_bytes(payload))
    except (binascii.Error, ValueError):
        logger.warning("%s: embedded image is not valid base64; dropped", name)
        return None
    return mime, raw


def _gunzip(raw: bytes, name: str) -> bytes | None:
    """Decompressed ``raw`` if it is gzip (``None`` when over the limit or broken), else ``raw``."""
    if not raw.startswith(b"\x1f\x8b"):
        return raw
    try:
        with gzip.GzipFile(fileobj=io.BytesIO(raw)) as f:
            out = f.read(MAX_IMAGE_BYTES + 1)
    except (OSError, EOFError, zlib.error):
        logger.warning("%s: embedded compressed SVG cannot be decompressed; dropped", name)
        return None
    if len(out) > MAX_IMAGE_BYTES:
        logger.warning("%s: embedded SVG over %d MB once decompressed; dropped", name, MAX_IMAGE_BYTES // 1_000_000)
        return None
    return out


def _looks_like_svg(raw: bytes) -> bool:
    head = raw[:512].lstrip(b"\xef\xbb\xbf \t\r\n").lower()
    return head.startswith(b"<") and b"<svg" in raw[:4096].lower()


def _embedded_svg(raw: bytes, name: str, depth: int) -> str | None:
    """A base64 ``data:image/svg+xml`` URI of the sanitised embedded SVG, ``None`` if it is refused."""
    if depth >= MAX_SVG_NESTING:
        logger.warning("%s: SVG images nested more than %d deep; dropped", name, MAX_SVG_NESTING)
        return None
    from flexiclip.svg.security import parse_svg_safely  # the module imports nothing of this one

    inner = parse_svg_safely(raw, f"{name} (embedded SVG image)")  # refused as the clipart itself would be
    sanitise(inner, f"{name} (embedded SVG image)", depth + 1)
    text = ET.tostring(inner, encoding="unicode").encode()
    return "data:image/svg+xml;base64," + base64.b64encode(text).decode("ascii")


def safe_data_image(uri: str, name: str = "SVG", depth: int = 0) -> str | None:
    """The ``data:`` URI to keep for an embedded image, or ``None`` to drop it (see the module doc).

    Parameters
    ----------
    uri : str
        The ``href`` value.
    name : str
        File name for messages.
    depth : int
        How many embedded SVG images hold this one.
    """
    got = _payload(uri, name)
    if got is None:
        return None
    mime, raw = got
    if mime == "image/svg+xml" or (not mime and (raw.startswith(b"\x1f\x8b") or _looks_like_svg(raw))):
        svg = _gunzip(raw, name)
        return None if svg is None else _embedded_svg(svg, name, depth)
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(io.BytesIO(raw)) as im:  # reads the header only
            w, h = im.size
            fmt = (im.format or "").upper()
    except (UnidentifiedImageError, OSError, ValueError, Image.DecompressionBombError):
        logger.warning("%s: embedded image cannot be decoded; dropped", name)
        return None
    if fmt not in ("PNG", "JPEG", "GIF", "WEBP"):
        logger.warning("%s: embedded %s image is not PNG/JPEG/GIF/WebP; dropped", name, fmt or "unknown")
        return None
    if w * h > MAX_IMAGE_PIXELS:
        logger.warning("%s: embedded image of %dx%d px is over the limit; dropped", name, w, h)
        return None
    return uri


def sanitise(root: ET.Element, name: str = "SVG", depth: int = 0) -> None:
    """Remove every reference to a resource outside the document, in place (see the module doc).

    ``depth`` is the number of embedded SVG images holding ``root`` (0 for the clipart itself).
    """
    for el in root.iter():
        if not str(el.tag).startswith("{"):  # a document without xmlns: resvg needs the SVG namespace
            el.tag = f"{{{SVG_NS}}}{el.tag}"
        tag = local_tag(el)
        if tag == "style" and el.text:
            el.text = _EXTERNAL_URL.sub("none", _CSS_AT_RULE.sub("", el.text))
        for key, value in list(el.attrib.items()):
            if key.startswith(f"{{{SVG_NS}}}"):  # ``svg:href`` and the like are no SVG attributes (resvg ignores them)
                del el.attrib[key]
            elif key in HREF_KEYS:
                if value.strip().startswith("#"):
                    continue
                kept = safe_data_image(value, name, depth) if tag in ("image", "feImage") else None
                if kept is None:
                    del el.attrib[key]
                elif kept != value:
                    el.set(key, kept)
            elif "url(" in value.lower():
                el.set(key, _EXTERNAL_URL.sub("none", value))
