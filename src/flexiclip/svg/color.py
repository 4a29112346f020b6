"""CSS colours: ``#hex``, ``rgb()`` / ``rgba()`` (integers, floats, percentages), ``hsl()``, keywords.

``rgb()`` components follow CSS Color 4 as resvg reads them: each is a number
(0-255, fractions allowed) or a percentage, clamped and rounded to the nearest
integer; alpha is a number in [0, 1] or a percentage, clamped. Commas or spaces
separate the components, ``/`` may precede alpha. ``hsl()`` and the colour
keywords are read by ``svgelements``.
"""

from __future__ import annotations

import re

import svgelements as se

RGBA = tuple[float, float, float, float]

_HEX_RE = re.compile(r"^#(?:[0-9a-f]{3}|[0-9a-f]{4}|[0-9a-f]{6}|[0-9a-f]{8})$")
_HSL_RE = re.compile(r"^hsla?\([^()]*\)$")
_RGB_RE = re.compile(r"^rgba?\(([^()]*)\)$")
_COMPONENT = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:e[+-]?\d+)?%?$")


def _component(text: str, scale: float) -> float | None:
    """A number, or a percentage of ``scale``; ``None`` when it does not parse."""
    if not _COMPONENT.match(text):
        return None
    return float(text[:-1]) / 100.0 * scale if text.endswith("%") else float(text)


def _parse_rgb(args: str) -> RGBA | None:
    """``rgb()`` / ``rgba()`` arguments → straight RGBA in [0, 1], or ``None`` if malformed."""
    body, _, alpha_text = args.partition("/")
    parts = [p for p in re.split(r"[\s,]+", body.strip()) if p]
    if alpha_text:
        parts.append(alpha_text.strip())
    if len(parts) not in (3, 4):
        return None
    rgb = [_component(p, 255.0) for p in parts[:3]]
    alpha = _component(parts[3], 1.0) if len(parts) == 4 else 1.0
    if alpha is None or any(c is None for c in rgb):
        return None
    r, g, b = (round(min(max(c, 0.0), 255.0)) / 255.0 for c in rgb if c is not None)
    return (r, g, b, min(max(alpha, 0.0), 1.0))


def parse_color(text: str | None) -> RGBA | None:
    """A CSS colour as straight RGBA in [0, 1], or ``None`` when not a colour.

    Accepts ``#rgb``, ``#rgba``, ``#rrggbb``, ``#rrggbbaa``, ``rgb()``,
    ``rgba()``, ``hsl()``, ``hsla()``, the SVG colour keywords and
    ``transparent``; ``none``, ``currentColor`` and ``url(...)`` are handled
    by :func:`flexiclip.svg.style.resolve_paint`.
    """
    if text is None:
        return None
    v = text.strip().lower()
    m = _RGB_RE.match(v)
    if m is not None:
        return _parse_rgb(m.group(1))
    valid = (
        bool(_HEX_RE.match(v))
        or bool(_HSL_RE.match(v.replace(" ", "")))
        or (v.isalpha() and (v == "black" or se.Color.parse_color_lookup(v) != se.Color.rgb_to_int(0, 0, 0)))
    )
    if not valid:
        return None
    try:
        c = se.Color(v)
    except (ValueError, TypeError, IndexError):
        return None
    if c.value is None:
        return None
    return (c.red / 255.0, c.green / 255.0, c.blue / 255.0, c.alpha / 255.0)
