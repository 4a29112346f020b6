"""SVG styling: lengths, colours, CSS rules and the property cascade.

The cascade follows SVG/CSS closely enough for clipart: presentation
attributes have the lowest priority, then ``<style>`` rules (simple selectors
``*``, ``tag``, ``.class``, ``#id`` and their compounds, by specificity then
source order), then the ``style=`` attribute. Inherited properties (fill,
stroke, ...) pass from parent to child; ``opacity`` is multiplied down the tree
and ``display: none`` hides a whole subtree.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

from flexiclip.svg.color import parse_color as parse_color  # re-exported: callers import it from here

#: Pixels per unit, CSS reference (96 px per inch; 1 em = 16 px; 1 ex = 8 px).
_UNITS: dict[str, float] = {
    "": 1.0,
    "px": 1.0,
    "pt": 96.0 / 72.0,
    "pc": 16.0,
    "mm": 96.0 / 25.4,
    "cm": 96.0 / 2.54,
    "in": 96.0,
    "em": 16.0,
    "ex": 8.0,
}
_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_LENGTH_RE = re.compile(rf"^\s*({_NUMBER})\s*(px|pt|pc|mm|cm|in|em|ex|%)?\s*$", re.IGNORECASE)
_NUMBER_RE = re.compile(_NUMBER)
_URL = r"url\(\s*['\"]?#([^'\")\s]+)['\"]?\s*\)"  # url(#id), the id in group 1
_URL_RE = re.compile(rf"^{_URL}\s*(.*)$", re.IGNORECASE)  # a paint: the fallback in group 2
_URL_ID_RE = re.compile(rf"^\s*{_URL}", re.IGNORECASE)
_SIMPLE_SELECTOR = re.compile(r"^(\*|[A-Za-z][\w-]*)?((?:[#.][\w-]+)*)$")

#: Properties that children inherit from their parent.
INHERITED: tuple[str, ...] = (
    "color",
    "fill",
    "fill-opacity",
    "fill-rule",
    "stroke",
    "stroke-opacity",
    "stroke-width",
    "stroke-linecap",
    "stroke-linejoin",
    "stroke-miterlimit",
    "stroke-dasharray",
    "stroke-dashoffset",
    "visibility",
    "paint-order",
)
#: Every property read from attributes, CSS rules and ``style=``.
PROPERTIES: frozenset[str] = frozenset(INHERITED + ("opacity", "display", "transform", "stop-color", "stop-opacity"))


def parse_length(text: str | None, reference: float = 100.0) -> float | None:
    """A length in user units (px), or ``None`` when missing or malformed.

    Parameters
    ----------
    text : str or None
        e.g. ``"12"``, ``"3mm"``, ``"50%"``.
    reference : float
        Length that ``100%`` stands for.
    """
    if text is None:
        return None
    m = _LENGTH_RE.match(text)
    if m is None:
        return None
    value = float(m.group(1))
    unit = (m.group(2) or "").lower()
    return value * reference / 100.0 if unit == "%" else value * _UNITS[unit]


def parse_numbers(text: str | None) -> list[float]:
    """All numbers in a list such as ``points``, ``viewBox`` or ``stroke-dasharray``."""
    return [float(t) for t in _NUMBER_RE.findall(text or "")]


def parse_opacity(text: str | None) -> float | None:
    """An opacity (number or percentage) clamped to [0, 1]; ``None`` if malformed."""
    if text is None:
        return None
    text = text.strip()
    try:
        value = float(text[:-1]) / 100.0 if text.endswith("%") else float(text)
    except ValueError:
        return None
    return min(max(value, 0.0), 1.0)


def hex_color(rgb: tuple[float, float, float]) -> str:
    """``#rrggbb`` for straight RGB in [0, 1]."""
    return "#" + "".join(f"{min(max(round(c * 255.0), 0), 255):02x}" for c in rgb)


def fmt(value: float) -> str:
    """Short decimal text for an attribute value (``1``, ``0.5``, ``2.25``)."""
    text = f"{value:.6g}"
    return "0" if text == "-0" else text


@dataclass(frozen=True)
class CssRule:
    """One simple-selector rule of a ``<style>`` sheet.

    Attributes
    ----------
    tag, element_id : str or None
        Required tag name / id (``None`` matches any).
    classes : frozenset of str
        Classes the element must all carry.
    specificity : tuple of int
        ``(ids, classes, tags)``; with ``order`` decides precedence.
    order : int
        Position in the document's style sheets.
    declarations : dict of str to str
    """

    tag: str | None
    element_id: str | None
    classes: frozenset[str]
    specificity: tuple[int, int, int]
    order: int
    declarations: dict[str, str]

    def matches(self, tag: str, element_id: str | None, classes: set[str]) -> bool:
        """Whether an element with this tag, id and classes is selected."""
        return (
            (self.tag is None or self.tag == tag)
            and (self.element_id is None or self.element_id == element_id)
            and self.classes <= classes
        )


def parse_declarations(text: str) -> dict[str, str]:
    """``"a: b; c: d"`` → ``{"a": "b", "c": "d"}`` (``!important`` dropped)."""
    out: dict[str, str] = {}
    for item in text.split(";"):
        key, sep, value = item.partition(":")
        if sep:
            value = re.sub(r"!\s*important\s*$", "", value.strip(), flags=re.IGNORECASE).strip()
            if key.strip() and value:
                out[key.strip().lower()] = value
    return out


def parse_stylesheet(text: str, start_order: int = 0) -> list[CssRule]:
    """Rules with simple selectors from CSS text; other selectors are skipped."""
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.DOTALL)
    text = re.sub(r"@[^{};]*;", "", text)  # @import, @charset
    rules: list[CssRule] = []
    order = start_order
    for selectors, body in re.findall(r"([^{}]+)\{([^{}]*)\}", text):
        decls = parse_declarations(body)
        for sel in selectors.split(","):
            m = _SIMPLE_SELECTOR.match(sel.strip())
            if m is None or not sel.strip() or sel.strip().startswith("@"):
                continue
            tag = m.group(1) if m.group(1) not in (None, "*") else None
            parts = re.findall(r"[#.][\w-]+", m.group(2))
            ids = [p[1:] for p in parts if p[0] == "#"]
            classes = frozenset(p[1:] for p in parts if p[0] == ".")
            if len(ids) > 1:
                continue
            spec = (len(ids), len(classes), 1 if tag else 0)
            rules.append(CssRule(tag, ids[0] if ids else None, classes, spec, order, decls))
            order += 1
    return rules


def declared_properties(
    attrib: Mapping[str, str], tag: str, rules: list[CssRule]
) -> dict[str, str]:
    """Properties an element declares: attributes < CSS rules < ``style=``."""
    out = {k: v.strip() for k, v in attrib.items() if k in PROPERTIES}
    element_id = attrib.get("id")
    classes = set(attrib.get("class", "").split())
    for rule in sorted(
        (r for r in rules if r.matches(tag, element_id, classes)), key=lambda r: (r.specificity, r.order)
    ):
        out.update({k: v for k, v in rule.declarations.items() if k in PROPERTIES})
    if "style" in attrib:
        out.update({k: v for k, v in parse_declarations(attrib["style"]).items() if k in PROPERTIES})
    return out


@dataclass(frozen=True)
class ComputedStyle:
    """Computed paint properties of an element (lengths in its user units).

    Attributes
    ----------
    values : dict of str to str
        Inherited properties as declared text (``fill``, ``stroke``, ...).
    stroke_width : float
        In the user units of the element that declared it.
    dasharray : tuple of float or None
        Dash lengths, ``None`` for solid strokes.
    dashoffset : float
    opacity : float
        Product of the ``opacity`` of the element and all its ancestors.
    hidden : bool
        ``display: none`` on the element or an ancestor.
    """

    values: dict[str, str] = field(
        default_factory=lambda: {
            "color": "black",
            "fill": "black",
            "stroke": "none",
            "fill-rule": "nonzero",
            "fill-opacity": "1",
            "stroke-opacity": "1",
            "stroke-linecap": "butt",
            "stroke-linejoin": "miter",
            "stroke-miterlimit": "4",
            "visibility": "visible",
        }
    )
    stroke_width: float = 1.0
    dasharray: tuple[float, ...] | None = None
    dashoffset: float = 0.0
    opacity: float = 1.0
    hidden: bool = False

    def child(self, declared: Mapping[str, str], viewport_diagonal: float) -> ComputedStyle:
        """The computed style of a child element declaring ``declared``.

        ``viewport_diagonal`` is the reference length for percentages
        (``sqrt((w² + h²) / 2)`` of the viewport).
        """
        values = dict(self.values)
        for key in INHERITED:
            value = declared.get(key)
            if value is None or value.lower() == "inherit":
                continue
            if key in ("fill-opacity", "stroke-opacity", "stroke-miterlimit"):
                number = parse_opacity(value) if key != "stroke-miterlimit" else _float(value)
                if number is None:
                    continue
                value = fmt(number)
            elif key in ("fill", "stroke") and not is_paint(value):
                continue
            elif key == "color" and parse_color(value) is None:
                continue
            values[key] = value
        width = self.stroke_width
        w = parse_length(declared.get("stroke-width"), viewport_diagonal)
        if w is not None and w >= 0:
            width = w
        dash = self.dasharray
        dash_text = declared.get("stroke-dasharray")
        if dash_text is not None and dash_text.lower() != "inherit":
            parsed = [parse_length(t, viewport_diagonal) for t in re.split(r"[\s,]+", dash_text.strip()) if t]
            lengths = [x for x in parsed if x is not None and x >= 0]
            if dash_text.strip().lower() == "none":
                dash = None
            elif lengths and len(lengths) == len(parsed) and sum(lengths) > 0:
                dash = tuple(lengths)
        offset = self.dashoffset
        off = parse_length(declared.get("stroke-dashoffset"), viewport_diagonal)
        if off is not None:
            offset = off
        own_opacity = parse_opacity(declared.get("opacity"))
        hidden = self.hidden or declared.get("display", "").strip().lower() == "none"
        return replace(
            self,
            values=values,
            stroke_width=width,
            dasharray=dash,
            dashoffset=offset,
            opacity=self.opacity * (1.0 if own_opacity is None else own_opacity),
            hidden=hidden,
        )


def is_paint(text: str) -> bool:
    """Whether ``text`` is a valid ``fill``/``stroke`` value."""
    low = text.strip().lower()
    return low in ("none", "currentcolor") or bool(_URL_RE.match(text.strip())) or parse_color(text) is not None


def url_id(value: str | None) -> str | None:
    """The id a ``url(#id)`` reference names (``None`` for anything else).

    Spaces inside the parentheses and single or double quotes around ``#id`` are allowed, and so
    is text after the closing parenthesis (a paint's fallback colour); ``url`` in any case. A
    reference without ``#`` (``url(c)``, a file, not an element of this document) names no id,
    as resvg and browsers read it.
    """
    m = _URL_ID_RE.match(value or "")
    return m.group(1) if m is not None else None


def _float(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


PaintLookup = Mapping[str, tuple[float, float, float, float] | None]


def resolve_paint(
    value: str, current_color: str, paint_servers: PaintLookup
) -> tuple[str, float]:
    """A paint value as ``("#rrggbb" or "none", alpha)``.

    Parameters
    ----------
    value : str
        ``fill`` / ``stroke`` text: a colour, ``none``, ``currentColor`` or
        ``url(#id) [fallback]``.
    current_color : str
        The element's ``color`` property.
    paint_servers : mapping
        Gradient/pattern id → representative straight RGBA (``None`` when it
        cannot be represented); gradients reduce to their mean colour.
    """
    v = value.strip()
    low = v.lower()
    if low == "none":
        return "none", 1.0
    if low == "currentcolor":
        v = current_color
    m = _URL_RE.match(v)
    if m is not None:
        rgba = paint_servers.get(m.group(1))
        if rgba is None:
            fallback = m.group(2).strip()
            return resolve_paint(fallback, current_color, paint_servers) if fallback else ("none", 1.0)
        return hex_color(rgba[:3]), rgba[3]
    rgba = parse_color(v)
    if rgba is None:
        return "none", 1.0
    return hex_color(rgba[:3]), rgba[3]


RGBA = tuple[float, float, float, float]


def gradient_mean_color(stops: list[tuple[float, RGBA]]) -> RGBA | None:
    """Mean colour over [0, 1] of a piecewise-linear gradient.

    Parameters
    ----------
    stops : list of (offset, rgba)
        Offsets in [0, 1] (clamped to be non-decreasing), straight RGBA.

    Returns
    -------
    tuple of float or None
        Straight RGBA; colour channels averaged with alpha weights so that
        transparent stops do not darken the result. ``None`` without stops.
    """
    if not stops:
        return None
    offs: list[float] = []
    prem: list[tuple[float, float, float, float]] = []
    last = 0.0
    for off, (r, g, b, a) in stops:
        last = max(last, min(max(off, 0.0), 1.0))
        offs.append(last)
        prem.append((r * a, g * a, b * a, a))
    xs = [0.0] + offs + [1.0]
    cs = [prem[0]] + prem + [prem[-1]]
    acc = [0.0, 0.0, 0.0, 0.0]
    for i in range(len(xs) - 1):
        w = xs[i + 1] - xs[i]
        for k in range(4):
            acc[k] += 0.5 * w * (cs[i][k] + cs[i + 1][k])
    alpha = acc[3]
    if alpha <= 1e-12:
        return (0.0, 0.0, 0.0, 0.0)
    return (acc[0] / alpha, acc[1] / alpha, acc[2] / alpha, alpha)
