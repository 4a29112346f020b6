"""A DOCTYPE with internal entities, expanded safely before the XML parser sees the document.

SVG editors write ``<!DOCTYPE svg PUBLIC "-//W3C//DTD SVG 1.1//EN" "http://…svg11.dtd">``
and some declare internal entities (``<!ENTITY ns_svg "http://www.w3.org/2000/svg">``,
a reused fill, a block of elements). :func:`expand_doctype` removes the DOCTYPE and
substitutes its internal entities, so the parser (which still forbids any DTD) never
expands anything itself. The external DTD named by ``PUBLIC`` / ``SYSTEM`` is never
loaded. Refused (:class:`~flexiclip.errors.InputError`): any declaration other than
``<!ENTITY name "value">`` and comments (external or parameter entities,
``<!ELEMENT>``, ``<!ATTLIST>``), an entity whose value refers to another entity
(the nesting of "billion laughs"), more than :data:`MAX_ENTITIES` entities, a value
over :data:`MAX_ENTITY_CHARS`, and an expanded document over :data:`MAX_EXPANDED_BYTES`.
"""

from __future__ import annotations

import re

from flexiclip.errors import InputError

#: Most entities a DOCTYPE may declare.
MAX_ENTITIES = 100
#: Longest entity value, characters.
MAX_ENTITY_CHARS = 65_536
#: Largest document once its entities are substituted, bytes.
MAX_EXPANDED_BYTES = 20_000_000
_DOCTYPE = re.compile(
    rb"<!DOCTYPE\s+[\w:.-]+(?:\s+(?:PUBLIC\s+(?:\"[^\"]*\"|'[^']*')\s+|SYSTEM\s+)(?:\"[^\"]*\"|'[^']*'))?"
    rb"\s*(?:\[(.*?)\]\s*)?>", re.DOTALL)
_ENTITY = re.compile(rb"<!ENTITY\s+([A-Za-z_][\w.-]*)\s+(?:\"([^\"]*)\"|'([^']*)')\s*>")
_COMMENT = re.compile(rb"<!--.*?-->", re.DOTALL)
_NAMED_REF = re.compile(rb"&(?!#)([A-Za-z_][\w.-]*);")
_PREDEFINED = frozenset({b"amp", b"lt", b"gt", b"quot", b"apos"})


def _refuse(name: str, why: str) -> InputError:
    return InputError(f"{name}: DOCTYPE/entity declarations are not allowed in SVG input ({why}; refused, "
                      "not expanded)")


def expand_doctype(data: bytes, name: str = "SVG") -> bytes:
    """``data`` without its DOCTYPE, internal entities substituted (unchanged when it has none).

    Raises
    ------
    InputError
        For what the module doc lists.
    """
    start = data.find(b"<!DOCTYPE")
    if start < 0:
        if b"<!entity" in data.lower() or b"<!doctype" in data[:4096].lower():
            raise _refuse(name, "a declaration outside a DOCTYPE")
        return data
    prolog = _COMMENT.sub(b"", re.sub(rb"<\?.*?\?>", b"", data[:start], flags=re.DOTALL))
    if prolog.lstrip(b"\xef\xbb\xbf").strip():
        raise _refuse(name, "a DOCTYPE after the document's start")
    m = _DOCTYPE.match(data, start)
    if m is None:
        raise _refuse(name, "a DOCTYPE that does not parse")
    subset = _COMMENT.sub(b"", m.group(1) or b"")
    entities: dict[bytes, bytes] = {}
    for decl in _ENTITY.finditer(subset):
        value = decl.group(2) if decl.group(2) is not None else decl.group(3)
        if len(value) > MAX_ENTITY_CHARS:
            raise _refuse(name, f"entity {decl.group(1).decode()!r} is over {MAX_ENTITY_CHARS} characters")
        if any(ref not in _PREDEFINED for ref in _NAMED_REF.findall(value)) or b"%" in value:
            raise _refuse(name, f"entity {decl.group(1).decode()!r} refers to another entity")
        entities.setdefault(decl.group(1), value)  # XML: the first declaration binds
    if _ENTITY.sub(b"", subset).strip():
        raise _refuse(name, "only internal <!ENTITY name \"value\"> declarations are accepted")
    if len(entities) > MAX_ENTITIES:
        raise _refuse(name, f"more than {MAX_ENTITIES} entities")
    rest = data[m.end():]
    if b"<!entity" in rest.lower() or b"<!doctype" in rest.lower():
        raise _refuse(name, "a second DOCTYPE")
    size = start + len(rest)
    for ref in _NAMED_REF.findall(rest):
        size += len(entities.get(ref, b"")) - len(ref) - 2
        if size > MAX_EXPANDED_BYTES:
            raise _refuse(name, f"entities expand the document over {MAX_EXPANDED_BYTES // 1_000_000} MB")
    body = _NAMED_REF.sub(lambda r: entities.get(r.group(1), r.group(0)), rest)
    return data[:start] + body
