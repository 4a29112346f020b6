"""SVG and XLink namespaces and the tag name of an element in the SVG namespace."""

from __future__ import annotations

import xml.etree.ElementTree as ET

SVG_NS = "http://www.w3.org/2000/svg"
XLINK_NS = "http://www.w3.org/1999/xlink"
XLINK_HREF = f"{{{XLINK_NS}}}href"
#: The attributes an ``href`` may stand in (SVG 2, then SVG 1.1).
HREF_KEYS = ("href", XLINK_HREF)


def local_tag(el: ET.Element) -> str | None:
    """Tag name in the SVG namespace (or none), ``None`` for foreign elements."""
    text = str(el.tag)
    if text.startswith("{"):
        ns, _, local = text[1:].partition("}")
        return local if ns == SVG_NS else None
    return text


def href_id(el: ET.Element) -> str | None:
    """The id an element's ``href`` / ``xlink:href`` points at inside the document, if any."""
    ref = (el.get("href") or el.get(XLINK_HREF) or "").strip()
    return ref[1:] if ref.startswith("#") else None
