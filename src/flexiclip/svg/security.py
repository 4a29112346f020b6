"""Safe, bounded parsing of SVG/XML files.

SVG is XML, and XML can carry entity declarations (billion laughs) and
references to external files or URLs. FlexiClip never lets the XML parser read
a DTD: a DOCTYPE is removed first, its internal entities substituted within
limits (:mod:`flexiclip.svg.entities`; anything else in it is refused), and a
document that loads an external resource or is over a size limit is refused.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import defusedxml.ElementTree as DET
from defusedxml import DefusedXmlException

from flexiclip.errors import InputError
from flexiclip.svg.entities import expand_doctype

#: Default limit on an SVG file's size in bytes (20 MB).
DEFAULT_MAX_SVG_BYTES = 20_000_000

_EXTERNAL_HREF = re.compile(r"^\s*(?!#)(?!data:)[^\s]", re.IGNORECASE)
_HREF_KEYS = ("href", "{http://www.w3.org/1999/xlink}href")
_SVG_NS = "http://www.w3.org/2000/svg"
#: Elements whose ``href`` makes a renderer load what it points at. Elsewhere a link loads
#: nothing (an ``<a>`` hyperlink, a gradient's invalid ``href="rect1"``) and the sanitiser drops it.
LOADING_TAGS = frozenset({"image", "use", "feImage", "tref"})


def read_svg_bytes(path: Path, max_bytes: int = DEFAULT_MAX_SVG_BYTES) -> bytes:
    """Read an SVG file, refusing missing files and files over ``max_bytes``."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"file not found: {path}")
    n = path.stat().st_size
    if n > max_bytes:
        raise InputError(
            f"{path.name} is {n / 1e6:.1f} MB, over the {max_bytes / 1e6:.0f} MB SVG limit "
            "(raise it with max_svg_bytes / --max-svg-mb if you trust the file)"
        )
    return path.read_bytes()


def parse_svg_safely(data: bytes, name: str = "SVG") -> ET.Element:
    """Parse SVG bytes into an element tree, refusing anything unsafe.

    Parameters
    ----------
    data : bytes
        The document.
    name : str
        File name for messages.

    Returns
    -------
    xml.etree.ElementTree.Element
        The root ``<svg>`` element.

    Raises
    ------
    InputError
        If the document is not well-formed XML, is not SVG, has a DOCTYPE that
        :func:`~flexiclip.svg.entities.expand_doctype` refuses, or loads an
        external resource (an ``<image>``, ``<use>``,
        ``<feImage>`` or ``<tref>`` whose ``href`` points to a file or URL,
        ``<script>``, ``<foreignObject>``). Links that load nothing (``<a href>``,
        an invalid ``href`` on a gradient, elements of other namespaces) are accepted.
    """
    data = expand_doctype(data, name)
    try:
        root: ET.Element = DET.fromstring(data, forbid_dtd=True, forbid_entities=True, forbid_external=True)
    except DefusedXmlException as exc:
        raise InputError(f"{name}: unsafe XML refused ({type(exc).__name__})") from None
    except ET.ParseError as exc:
        raise InputError(f"{name}: not a well-formed XML/SVG file ({exc})") from None
    if _local(root.tag) != "svg":
        raise InputError(f"{name}: root element is <{_local(root.tag)}>, not <svg>")
    for el in root.iter():
        tag = _local(el.tag)
        if tag in ("script", "foreignObject"):
            raise InputError(f"{name}: <{tag}> elements are not allowed in SVG input")
        if tag not in LOADING_TAGS or not str(el.tag).startswith(("{" + _SVG_NS + "}", tag)):
            continue  # a hyperlink, a link in another namespace: nothing is loaded
        for key in _HREF_KEYS:
            ref = el.get(key)
            if ref is not None and _EXTERNAL_HREF.match(ref):
                raise InputError(f"{name}: external reference {ref[:60]!r} is not allowed (embed it or remove it)")
    return root


def _local(tag: object) -> str:
    """Tag name without its XML namespace."""
    return str(tag).rsplit("}", 1)[-1]
