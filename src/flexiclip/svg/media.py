"""``@media`` rules of ``<style>`` sheets, decided once for the clipart's document.

A clipart is drawn as a still picture on a screen, in light mode, at the
document's own size. :func:`resolve_media` rewrites a style sheet so that each
``@media`` block whose condition holds is replaced by its rules, and every other
block is removed. resvg (which skips every ``@media`` block) and the project's CSS
parser then see the same flat sheet. The conditions:

* media types ``all`` and ``screen`` hold; ``print``, ``speech`` and any other type do not;
  ``not`` negates a query, ``only`` is ignored, a comma list holds if any query holds;
* ``prefers-color-scheme: light`` holds and ``dark`` does not; ``prefers-reduced-motion``
  holds for ``no-preference``; ``prefers-contrast`` for ``no-preference``;
* ``width`` / ``height`` (with ``min-`` / ``max-``) compare with the document's
  ``width`` / ``height`` in px (its view box size when they are missing or relative),
  ``orientation`` with their ratio; lengths take CSS units (``px``, ``em`` = 16 px, …);
* any other feature, and a condition that does not parse, does not hold.
"""

from __future__ import annotations

import re

from flexiclip.svg.style import parse_length

_FEATURE = re.compile(r"^\(\s*([a-z-]+)\s*(?::\s*([^)]*?))?\s*\)$", re.IGNORECASE)
_TRUE_TYPES = frozenset({"all", "screen"})
_PREFERENCES = {"prefers-color-scheme": "light", "prefers-reduced-motion": "no-preference",
                "prefers-contrast": "no-preference", "prefers-reduced-transparency": "no-preference"}


def _feature(text: str, width: float, height: float) -> bool:
    m = _FEATURE.match(text.strip())
    if m is None:
        return False
    name, value = m.group(1).lower(), (m.group(2) or "").strip().lower()
    if name in _PREFERENCES:
        if not value:  # a bare feature holds when its value is not the "none" one
            return name == "prefers-color-scheme"
        return value == _PREFERENCES[name]
    if name == "orientation":
        return value == ("portrait" if height >= width else "landscape")
    for axis, size in (("width", width), ("height", height)):
        if name.endswith(axis) and name in (axis, f"min-{axis}", f"max-{axis}"):
            if not value:
                return size > 0
            length = parse_length(value, 0.0)
            if length is None:
                return False
            return {"min": size >= length, "max": size <= length}.get(name[:3], abs(size - length) < 1e-9)
    return False


def media_matches(query_list: str, width: float, height: float) -> bool:
    """Whether a ``@media`` query list holds for a ``width × height`` px document on a light screen."""
    for query in query_list.split(","):
        words = query.strip()
        if not words:
            continue
        negate = False
        low = words.lower()
        if low.startswith("not "):
            negate, words = True, words[4:].strip()
        elif low.startswith("only "):
            words = words[5:].strip()
        ok = True
        for part in re.split(r"\s+and\s+", words, flags=re.IGNORECASE):
            part = part.strip()
            if part.startswith("("):
                ok = ok and _feature(part, width, height)
            else:
                ok = ok and part.lower() in _TRUE_TYPES
        if ok != negate:
            return True
    return False


def _block_end(text: str, start: int) -> int:
    """Index just past the ``}`` closing the block whose ``{`` is at ``start`` (``len(text)`` if open)."""
    depth = 0
    for i in range(start, len(text)):
        if text[i] == "{":
            depth += 1
        elif text[i] == "}":
            depth -= 1
            if depth == 0:
                return i + 1
    return len(text)


def resolve_media(css: str, width: float, height: float) -> str:
    """``css`` with each ``@media`` block unwrapped when it holds and removed when not (nested too)."""
    out: list[str] = []
    pos = 0
    for m in re.finditer(r"@media\b", css, flags=re.IGNORECASE):
        if m.start() < pos:
            continue
        brace = css.find("{", m.end())
        if brace < 0:
            break
        end = _block_end(css, brace)
        out.append(css[pos:m.start()])
        if media_matches(css[m.end():brace], width, height):
            out.append(resolve_media(css[brace + 1:end - 1], width, height))
        pos = end
    out.append(css[pos:])
    return "".join(out)
