"""DOCTYPEs: the standard SVG one and internal entities are accepted; anything that could blow up or load is not."""

from __future__ import annotations

import pytest

import flexiclip.svg.entities as entities
from flexiclip.errors import InputError
from flexiclip.svg.document import parse_svg_document
from flexiclip.svg.security import parse_svg_safely

NS = 'xmlns="http://www.w3.org/2000/svg"'
PUBLIC = 'PUBLIC "-//W3C//DTD SVG 1.1//EN" "http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd"'


def test_the_standard_svg_doctype_is_accepted_and_its_dtd_never_loaded() -> None:
    root = parse_svg_safely(f'<?xml version="1.0"?>\n<!DOCTYPE svg {PUBLIC}>\n<svg {NS}><rect/></svg>'.encode())
    assert root.tag.endswith("svg") and len(root) == 1


def test_internal_entities_are_substituted_in_attributes_and_content() -> None:
    doc = (f'<!DOCTYPE svg {PUBLIC} [\n  <!-- an Illustrator-style subset -->\n  <!ENTITY ns_svg "http://www.w3.org/2000/svg">'
           "\n  <!ENTITY fill 'green'>\n  <!ENTITY R \"<rect width='4' height='4' fill='&amp;fill;'/>\">\n]>"
           '<svg xmlns="&ns_svg;" viewBox="0 0 8 8"><rect width="8" height="8" fill="&fill;"/><g>&R;&R;</g></svg>')
    shapes = parse_svg_document(doc.encode(), 8).shapes
    assert [s.attributes["fill"] for s in shapes[:1]] == ["#008000"] and len(shapes) == 3


@pytest.mark.parametrize(("subset", "why"), [
    ('<!ENTITY a "x"><!ENTITY b "&a;&a;">', "refers to another entity"),  # the nesting of billion laughs
    ('<!ENTITY % p "x">', "only internal"),  # parameter entity
    ('<!ENTITY e SYSTEM "file:///etc/passwd">', "only internal"),  # external entity
    ('<!ENTITY e PUBLIC "x" "http://e.com/e">', "only internal"),
    ('<!ELEMENT svg ANY>', "only internal"),
    ('<!ATTLIST rect fill CDATA "red">', "only internal"),
])
def test_other_declarations_are_refused(subset: str, why: str) -> None:
    doc = f'<!DOCTYPE svg [{subset}]><svg {NS}><rect fill="&e;"/></svg>'
    with pytest.raises(InputError, match=f"DOCTYPE/entity.*{why}"):
        parse_svg_safely(doc.encode())


def test_expansion_is_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(entities, "MAX_EXPANDED_BYTES", 10_000)
    doc = f'<!DOCTYPE svg [<!ENTITY big "{"x" * 1000}">]><svg {NS}><desc>{"&big;" * 20}</desc></svg>'
    with pytest.raises(InputError, match="expand the document over"):
        parse_svg_safely(doc.encode())
    with pytest.raises(InputError, match="over 65536 characters"):
        parse_svg_safely(f'<!DOCTYPE svg [<!ENTITY big "{"x" * 70_000}">]><svg {NS}/>'.encode())


@pytest.mark.parametrize("doc", [
    f'<svg {NS}><!DOCTYPE svg><rect/></svg>',
    f'<!DOCTYPE svg><svg {NS}/><!DOCTYPE svg>',
    f'<svg {NS}><desc><![CDATA[<!ENTITY x "y">]]></desc></svg>',
])
def test_stray_declarations_are_refused(doc: str) -> None:
    with pytest.raises(InputError, match="DOCTYPE/entity"):
        parse_svg_safely(doc.encode())
