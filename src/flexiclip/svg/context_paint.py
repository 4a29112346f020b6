"""``context-fill`` / ``context-stroke`` under an inlined ``<use>`` (SVG 2 context paint).

Inside a ``<use>``'s target, ``context-fill`` means the ``<use>``'s own fill (and
``context-stroke`` its stroke). Inlining the ``<use>`` as a ``<g>``
(:func:`flexiclip.svg.source.inline_uses`) loses that context, so the inliner
substitutes the values: :func:`paint_of` gives the fill and stroke a ``<use>``
draws with (its ``style=`` or attributes, else what it inherits), and
:func:`substitute` writes them into the copied subtree. Markers keep their own
context (the marked shape, which resvg resolves), so ``<marker>`` subtrees are
left alone. ``<style>`` sheet rules are not consulted for the ``<use>``'s paint.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

from flexiclip.svg.names import local_tag
from flexiclip.svg.style import parse_declarations

#: ``(fill, stroke)`` paint values.
Paint = tuple[str, str]
#: The initial paint (no ancestor sets one).
INITIAL: Paint = ("black", "none")
#: The context outside every ``<use>``: context paint draws nothing there.
NO_CONTEXT: Paint = ("none", "none")
_CONTEXT = re.compile(r"\bcontext-(fill|stroke)\b", re.IGNORECASE)


def _declared(el: ET.Element, key: str) -> str | None:
    style = parse_declarations(el.get("style", ""))
    value = style.get(key, el.get(key))
    return None if value is None or value.strip().lower() == "inherit" else value.strip()


def paint_of(el: ET.Element, inherited: Paint) -> Paint:
    """``(fill, stroke)`` ``el`` draws with, given its parent's (context values already substituted)."""
    fill, stroke = _declared(el, "fill"), _declared(el, "stroke")
    return (inherited[0] if fill is None else fill, inherited[1] if stroke is None else stroke)


def _replace(text: str, context: Paint) -> str:
    return _CONTEXT.sub(lambda m: context[0] if m.group(1).lower() == "fill" else context[1], text)


def substitute(el: ET.Element, context: Paint, *, subtree: bool = True) -> None:
    """Replace ``context-fill`` / ``context-stroke`` by ``context`` in ``el`` (and its subtree), in place."""
    if local_tag(el) == "marker":
        return
    for key in ("fill", "stroke", "style"):
        value = el.get(key)
        if value is not None and "context-" in value.lower():
            el.set(key, _replace(value, context))
    if subtree:
        for child in el:
            substitute(child, context)
