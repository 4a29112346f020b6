"""The document-order walk of an SVG tree: every drawable element → one raw shape in root user units.

The document is parsed once, safely (:func:`flexiclip.svg.security.parse_svg_safely`),
and its element tree walked in document order by :class:`Walker`. Each drawable
element (``path``, ``rect``, ``circle``, ``ellipse``, ``line``, ``polyline``,
``polygon``, also through ``<use>``) gives exactly one :class:`RawShape`, hidden or
not, so AniClipart layer files (1-based ``<path>`` order) index the shapes
directly. Group transforms are composed and applied to the points; the CSS cascade
gives each shape its computed style. :mod:`flexiclip.svg.document` then maps the
raw shapes onto the canvas as :class:`~flexiclip.svg.shape.SvgShape`.

Not represented in the flattened shapes: text and ``<image>`` (skipped with a
warning), clip paths, masks, filters and markers (ignored); gradient and
pattern paints become their mean colour. Textures do not come from the shapes
but from the source document itself (:mod:`flexiclip.svg.source`), and
gradients are kept beside each shape as :class:`~flexiclip.svg.paint.ShapePaint`.

Coordinates, lengths and transform entries beyond :data:`MAX_COORDINATE` are
refused (:func:`check_range`) before any arithmetic on them could overflow.
"""

from __future__ import annotations

import logging
import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from flexiclip.errors import InputError
from flexiclip.svg.canvas import apply_affine
from flexiclip.svg.conditions import conditions_pass
from flexiclip.svg.geometry import (
    Commands,
    ellipse_commands,
    fit_viewbox,
    parse_transform,
    path_commands,
    poly_commands,
    rect_commands,
    translate,
)
from flexiclip.svg.names import XLINK_HREF, href_id, local_tag
from flexiclip.svg.style import (
    ComputedStyle,
    CssRule,
    declared_properties,
    gradient_mean_color,
    parse_color,
    parse_length,
    parse_numbers,
    parse_opacity,
    parse_stylesheet,
)

logger = logging.getLogger(__name__)

_SHAPE_TAGS = frozenset({"path", "rect", "circle", "ellipse", "line", "polyline", "polygon"})
#: Elements whose children the walk enters (and ``<symbol>`` through a ``<use>``).
CONTAINER_TAGS = frozenset({"g", "a", "svg", "switch"})
_MAX_DEPTH = 200
_PATH_LETTERS = re.compile(r"[MLHVCSQTZmlhvcsqtz]")
#: Largest magnitude of a coordinate, length or transform entry accepted (user units, and
#: canvas pixels once mapped): far beyond any drawing, far below where float arithmetic overflows.
MAX_COORDINATE = 1e9


def check_range(values: float | Iterable[float] | np.ndarray, name: str, what: str,
                units: str = "user units", hint: str = "scale the drawing down") -> None:
    """Refuse values whose magnitude is over :data:`MAX_COORDINATE` (or that are not finite).

    Parameters
    ----------
    values : float, iterable of float or np.ndarray
        Any shape.
    name : str
        File name for the message.
    what : str
        What the values are (``"<rect> coordinate"``, ``"<g> transform"``, ...).
    units, hint : str
        The values' units and what to do, for the message.

    Raises
    ------
    InputError
        One line naming the file, the offending value and the limit.
    """
    a = np.abs(np.asarray(values, dtype=np.float64))
    if a.size and not a.max() <= MAX_COORDINATE:  # NaN fails too
        bad = float(np.asarray(values, dtype=np.float64)[~(a <= MAX_COORDINATE)].flat[0])
        raise InputError(f"{name}: {what} {bad:.3g} is out of range (over ±{MAX_COORDINATE:.0e} {units}); {hint}")


@dataclass
class RawShape:
    """A shape in root user units before the canvas map.

    Attributes
    ----------
    commands : str
        Absolute commands from ``"MLQCZ"``.
    points : np.ndarray
        ``(P, 2)`` float64 points in root user units (the element's transforms applied).
    style : ComputedStyle
        The element's computed style.
    scale : float
        ``sqrt |det|`` of the element → root linear map (scales stroke widths).
    element : xml.etree.ElementTree.Element
        The element that draws the shape.
    matrix : np.ndarray
        ``(3, 3)`` element user units → root user units.
    """

    commands: str
    points: np.ndarray
    style: ComputedStyle
    scale: float
    element: ET.Element
    matrix: np.ndarray


class Walker:
    """Document-order traversal with the CSS cascade and transform stack.

    Parameters
    ----------
    root : xml.etree.ElementTree.Element
        The document; its ``<style>`` sheets and ids are read at once.
    name : str
        File name for messages.
    max_commands : int
        Limit on the total number of path commands.
    ids : dict of str to Element, optional
        The ids to resolve ``<use>`` and paint references with (default: those of ``root``).

    Attributes
    ----------
    shapes : list of RawShape
        After :meth:`walk`, one per drawable element in document order.
    element_matrices : dict of int to np.ndarray
        ``id(element)`` → ``(3, 3)`` its user units → root user units, for every visited element.
    ids, rules, paint_servers
        The document's ids, simple-selector style rules and gradient/pattern mean colours.
    """

    def __init__(self, root: ET.Element, name: str, max_commands: int,
                 ids: dict[str, ET.Element] | None = None) -> None:
        self.name = name
        self.max_commands = max_commands
        self.max_elements = max(max_commands, 10_000)
        self.visited = 0
        self.num_commands = 0
        self.shapes: list[RawShape] = []
        self.element_matrices: dict[int, np.ndarray] = {}
        self.ids: dict[str, ET.Element] = {}
        self.rules: list[CssRule] = []
        for el in root.iter():
            if local_tag(el) == "style" and el.text:
                self.rules += parse_stylesheet(el.text, start_order=len(self.rules))
            if el.get("id") is not None:
                self.ids.setdefault(el.get("id", ""), el)
        if ids is not None:  # ids of the document before <use> inlining (copies come second)
            self.ids = dict(ids)
        self.paint_servers: dict[str, tuple[float, float, float, float] | None] = {}
        for key, el in self.ids.items():
            tag = local_tag(el)
            if tag in ("linearGradient", "radialGradient"):
                self.paint_servers[key] = gradient_mean_color(self._stops(el, set()))
            elif tag == "pattern":
                self.paint_servers[key] = (0.5, 0.5, 0.5, 1.0)
                logger.warning("%s: pattern paint #%s drawn as flat grey", name, key)

    def _stops(self, grad: ET.Element, seen: set[str]) -> list[tuple[float, tuple[float, float, float, float]]]:
        stops = []
        for st in grad:
            if local_tag(st) != "stop":
                continue
            decl = declared_properties(dict(st.attrib), "stop", self.rules)
            off_text = st.get("offset", "0").strip()
            off = parse_opacity(off_text) or 0.0
            rgba = parse_color(decl.get("stop-color", "black")) or (0.0, 0.0, 0.0, 1.0)
            op = parse_opacity(decl.get("stop-opacity"))
            stops.append((off, rgba[:3] + (rgba[3] * (1.0 if op is None else op),)))
        key = href_id(grad)
        if not stops and key is not None and key not in seen:
            ref = self.ids.get(key)
            if ref is not None:
                return self._stops(ref, seen | {key})
        return stops

    def expanded_count(self, el: ET.Element, depth: int = 0, active: set[int] | None = None,
                       memo: dict[int, int] | None = None) -> int:
        """Number of elements the walk will visit from ``el`` (``<use>`` expanded), memoised.

        Raises :class:`InputError` as soon as it passes the element limit, so an
        exponential ``<use>`` chain is refused in time linear in the file size.
        """
        active = set() if active is None else active
        memo = {} if memo is None else memo
        if depth > _MAX_DEPTH:
            raise InputError(f"{self.name}: elements nested more than {_MAX_DEPTH} deep; flatten the groups")
        key = id(el)
        if key in memo:
            return memo[key]
        if key in active:  # a cycle: the walk skips it
            return 0
        active.add(key)
        tag = local_tag(el)
        n = 1
        if tag == "use":
            key_id = href_id(el)
            target = self.ids.get(key_id) if key_id is not None else None
            if target is not None:
                n += self.expanded_count(target, depth + 1, active, memo)
        elif tag in CONTAINER_TAGS or tag == "symbol":
            n += sum(self.expanded_count(child, depth + 1, active, memo) for child in el)
        if n > self.max_elements:
            raise InputError(f"{self.name}: more than {self.max_elements} elements (after expanding <use>); "
                             "simplify the drawing")
        active.discard(key)
        memo[key] = n
        return n

    # -- traversal -------------------------------------------------------------------------
    def walk(self, el: ET.Element, style: ComputedStyle, matrix: np.ndarray, viewport: tuple[float, float],
             depth: int = 0, ancestors: tuple[str, ...] = (), via_use: bool = False) -> None:
        """Visit ``el`` with its parent's style and matrix.

        ``ancestors`` holds the ids of the ancestors (document and ``<use>``
        chain); ``via_use`` is true when ``el`` is the target of a ``<use>``.
        """
        self.visited += 1
        if self.visited > self.max_elements:
            raise InputError(f"{self.name}: more than {self.max_elements} elements (after expanding <use>); "
                             "simplify the drawing")
        if depth > _MAX_DEPTH:
            raise InputError(f"{self.name}: elements nested more than {_MAX_DEPTH} deep; flatten the groups")
        tag = local_tag(el)
        if tag is None or (depth > 0 and not conditions_pass(el)):
            return
        attrib = dict(el.attrib)
        if "id" in attrib:  # ancestors' ids: a <use> of one of them would recurse forever
            ancestors = ancestors + (attrib["id"],)
        declared = declared_properties(attrib, tag, self.rules)
        diag = math.sqrt((viewport[0] ** 2 + viewport[1] ** 2) / 2.0)
        style = style.child(declared, diag)
        if depth > 0:  # the root's transform is applied by the caller
            text = declared.get("transform")
            local = parse_transform(text, self.name)
            matrix = matrix @ local if text is None else self._compose(matrix, local, f"<{tag}> transform")
        self.element_matrices[id(el)] = matrix
        if tag in _SHAPE_TAGS:
            self._add_shape(el, tag, attrib, style, matrix, viewport)
        elif tag == "use":
            self._use(attrib, style, matrix, viewport, depth, ancestors)
        elif tag in CONTAINER_TAGS or (tag == "symbol" and via_use):
            if tag == "svg" and depth > 0:
                matrix, viewport = self._nested_viewport(attrib, matrix, viewport)
            for child in el:
                self.walk(child, style, matrix, viewport, depth + 1, ancestors)
                if tag == "switch" and local_tag(child) is not None and conditions_pass(child):
                    break  # <switch> renders its first direct child whose conditions hold
        elif tag == "image":
            logger.info("%s: <image> is drawn in the texture and moves as a whole in vector frames", self.name)
        elif tag == "text":
            logger.warning("%s: <text> elements are not supported and are skipped", self.name)

    def _compose(self, matrix: np.ndarray, local: np.ndarray, what: str) -> np.ndarray:
        """``matrix @ local``, both factors and the product checked by :func:`check_range`."""
        check_range(local, self.name, what)
        out: np.ndarray = matrix @ local
        check_range(out, self.name, what)
        return out

    def _nested_viewport(self, attrib: dict[str, str], matrix: np.ndarray,
                         viewport: tuple[float, float]) -> tuple[np.ndarray, tuple[float, float]]:
        x = parse_length(attrib.get("x"), viewport[0]) or 0.0
        y = parse_length(attrib.get("y"), viewport[1]) or 0.0
        w = parse_length(attrib.get("width", "100%"), viewport[0]) or viewport[0]
        h = parse_length(attrib.get("height", "100%"), viewport[1]) or viewport[1]
        check_range((x, y, w, h), self.name, "nested <svg> position or size")
        matrix = self._compose(matrix, translate(x, y), "nested <svg> position")
        vb = parse_numbers(attrib.get("viewBox"))
        if len(vb) == 4 and vb[2] > 0 and vb[3] > 0:
            check_range(vb, self.name, "nested <svg> viewBox")
            fit = fit_viewbox((vb[0], vb[1], vb[2], vb[3]), w, h, attrib.get("preserveAspectRatio"))
            matrix = self._compose(matrix, fit, "nested <svg> viewBox")
            return matrix, (vb[2], vb[3])
        return matrix, (w, h)

    def _use(self, attrib: dict[str, str], style: ComputedStyle, matrix: np.ndarray,
             viewport: tuple[float, float], depth: int, ancestors: tuple[str, ...]) -> None:
        href = (attrib.get("href") or attrib.get(XLINK_HREF) or "").strip()
        if not href.startswith("#"):
            return
        key = href[1:]
        target = self.ids.get(key)
        if target is None or key in ancestors:
            if key in ancestors:
                logger.warning("%s: <use> of #%s refers to its own ancestor; skipped", self.name, key)
            return
        x = parse_length(attrib.get("x"), viewport[0]) or 0.0
        y = parse_length(attrib.get("y"), viewport[1]) or 0.0
        matrix = self._compose(matrix, translate(x, y), "<use> position")
        if local_tag(target) == "symbol":
            vb = parse_numbers(target.get("viewBox"))
            w = parse_length(attrib.get("width", "100%"), viewport[0]) or viewport[0]
            h = parse_length(attrib.get("height", "100%"), viewport[1]) or viewport[1]
            if len(vb) == 4 and vb[2] > 0 and vb[3] > 0:
                check_range((*vb, w, h), self.name, "<symbol> viewBox or <use> size")
                matrix = self._compose(matrix, fit_viewbox((vb[0], vb[1], vb[2], vb[3]), w, h,
                                                               target.get("preserveAspectRatio")), "<symbol> viewBox")
                viewport = (vb[2], vb[3])
        self.walk(target, style, matrix, viewport, depth + 1, ancestors, via_use=True)

    def _add_shape(self, el: ET.Element, tag: str, attrib: dict[str, str], style: ComputedStyle, matrix: np.ndarray,
                   viewport: tuple[float, float]) -> None:
        vw, vh = viewport
        diag = math.sqrt((vw**2 + vh**2) / 2.0)

        def length(key: str, ref: float, default: float = 0.0) -> float:
            value = parse_length(attrib.get(key), ref)
            return default if value is None else value

        geometry: Commands
        if tag == "path":
            d = attrib.get("d", "")
            check_range(parse_numbers(d), self.name, "<path> number")  # radii too: before the arc maths
            geometry = path_commands(d, self.name)
        elif tag == "rect":
            rx_v = parse_length(attrib.get("rx"), vw)
            ry_v = parse_length(attrib.get("ry"), vh)
            rx = rx_v if rx_v is not None else (ry_v or 0.0)
            ry = ry_v if ry_v is not None else rx
            geometry = rect_commands(length("x", vw), length("y", vh), length("width", vw),
                                     length("height", vh), rx, ry)
        elif tag == "circle":
            r = length("r", diag)
            geometry = ellipse_commands(length("cx", vw), length("cy", vh), r, r)
        elif tag == "ellipse":
            rx_v = parse_length(attrib.get("rx"), vw)
            ry_v = parse_length(attrib.get("ry"), vh)
            rx = rx_v if rx_v is not None else (ry_v or 0.0)
            ry = ry_v if ry_v is not None else rx
            geometry = ellipse_commands(length("cx", vw), length("cy", vh), rx, ry)
        elif tag == "line":
            geometry = ("ML", [(length("x1", vw), length("y1", vh)), (length("x2", vw), length("y2", vh))])
        else:
            geometry = poly_commands(parse_numbers(attrib.get("points")), closed=tag == "polygon")
        commands, pts = geometry
        self.num_commands += len(commands)
        if self.num_commands > self.max_commands:
            raise InputError(f"{self.name}: more than {self.max_commands} path commands; "
                             "simplify the drawing or raise max_path_commands")
        local = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        check_range(local, self.name, f"<{tag}> coordinate")
        points = apply_affine(matrix, local)
        check_range(points, self.name, f"<{tag}> coordinate (transformed)")
        scale = math.sqrt(abs(float(np.linalg.det(matrix[:2, :2]))))
        self.shapes.append(RawShape(commands, points, style, scale, el, matrix))


def precheck_commands(root: ET.Element, name: str, max_commands: int) -> None:
    """Refuse huge documents before the (slow) path parse: count command letters."""
    total = 0
    for el in root.iter():
        tag = local_tag(el)
        if tag == "path":
            total += len(_PATH_LETTERS.findall(el.get("d", "")))
        elif tag in ("polyline", "polygon"):
            total += len(parse_numbers(el.get("points"))) // 2
        if total > max_commands:
            raise InputError(f"{name}: more than {max_commands} path commands; "
                             "simplify the drawing or raise max_path_commands")


