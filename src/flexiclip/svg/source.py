"""The source SVG document kept for rendering: sanitised, ``<use>`` inlined, mapped onto the canvas.

Textures are rendered by resvg from the document itself, so every paint
server, filter, mask, clip path, group opacity, stroke and embedded image is
drawn exactly as the original; the flattened :class:`SvgShape` list is only
geometry (silhouette, binding, vector export).

What resvg gets is the document already refused for DOCTYPE / entities /
external loads / ``<script>`` / ``<foreignObject>`` by
:func:`flexiclip.svg.security.parse_svg_safely`, and further:

- every reference to a resource outside the document removed, embedded images
  checked (:func:`flexiclip.svg.sanitise.sanitise`);
- each ``<use>`` in the drawn tree is replaced by a ``<g>`` holding a copy of
  its target, so every shape has one element of its own (layers hide shapes
  one by one, vector frames move them one by one).
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from flexiclip.svg.context_paint import INITIAL, NO_CONTEXT, Paint, paint_of, substitute
from flexiclip.svg.geometry import translate
from flexiclip.svg.names import HREF_KEYS, SVG_NS, XLINK_NS, href_id, local_tag
from flexiclip.svg.sanitise import MAX_IMAGE_BYTES, MAX_IMAGE_PIXELS, sanitise
from flexiclip.svg.resvg_render import render_svg_string
from flexiclip.svg.style import CssRule, fmt, parse_length, parse_numbers
from flexiclip.svg.walk import CONTAINER_TAGS

__all__ = ["MAX_IMAGE_BYTES", "MAX_IMAGE_PIXELS", "SvgSource", "inline_uses", "sanitise", "to_string"]

ET.register_namespace("", SVG_NS)
ET.register_namespace("xlink", XLINK_NS)


def _matrix_text(m: np.ndarray) -> str:
    return "matrix(" + " ".join(fmt(float(v)) for v in (m[0, 0], m[1, 0], m[0, 1], m[1, 1], m[0, 2], m[1, 2])) + ")"


def inline_uses(root: ET.Element, ids: dict[str, ET.Element], viewport: tuple[float, float]) -> ET.Element:
    """A copy of ``root`` whose drawn ``<use>`` elements are ``<g>`` copies of their targets.

    Mirrors the shape walk of :mod:`flexiclip.svg.walk`: only containers the walk
    enters are searched; a ``<use>`` whose target is missing or one of its own
    ancestors is removed; ``x``/``y`` and a ``<symbol>``'s view box become the
    group's transform. Element counts were bounded before (``expanded_count``).
    """
    out = copy.deepcopy(root)
    _inline_children(out, ids, viewport, _own_id(root), NO_CONTEXT, paint_of(out, INITIAL))
    return out


def _own_id(el: ET.Element) -> tuple[str, ...]:
    """``(id,)`` of an element that has a non-empty id, else ``()``."""
    key = el.get("id")
    return (key,) if key else ()


def _inline_children(el: ET.Element, ids: dict[str, ET.Element], viewport: tuple[float, float],
                     ancestors: tuple[str, ...], context: Paint, inherited: Paint) -> None:
    """Inline the ``<use>`` elements under ``el``.

    ``context`` is the paint of the nearest enclosing ``<use>`` (for ``context-fill``), ``inherited``
    the fill and stroke ``el`` passes to its children (:mod:`flexiclip.svg.context_paint`).
    """
    for i, child in enumerate(list(el)):
        tag = local_tag(child)
        own = ancestors + _own_id(child)
        if tag == "use":
            key = href_id(child)
            target = ids.get(key) if key is not None else None
            if target is None or key in own:
                el.remove(child)
                el.insert(i, ET.Element(f"{{{SVG_NS}}}g"))  # keeps positions (and <switch> choices) stable
                continue
            group = _use_group(child, target, viewport)
            substitute(group, context, subtree=False)  # the <use>'s own context-fill: the enclosing <use>'s
            paint = paint_of(group, inherited)
            for body in group:
                substitute(body, paint)
            el.remove(child)
            el.insert(i, group)
            _inline_children(group, ids, viewport, own + ((key,) if key else ()), paint, paint)
        elif tag in CONTAINER_TAGS:
            sub = viewport
            if tag == "svg":
                vb = parse_numbers(child.get("viewBox"))
                if len(vb) == 4 and vb[2] > 0 and vb[3] > 0:
                    sub = (vb[2], vb[3])
            _inline_children(child, ids, sub, own, context, paint_of(child, inherited))


def _use_group(use: ET.Element, target: ET.Element, viewport: tuple[float, float]) -> ET.Element:
    """``<g>`` standing for ``use``: its attributes, the x/y transform, a copy of ``target``.

    A ``<symbol>`` becomes a nested ``<svg>`` viewport (the ``<use>``'s
    ``width``/``height``, else 100 %; the symbol's ``viewBox`` and
    ``preserveAspectRatio``; clipped as resvg clips it); a target ``<svg>`` takes
    the ``<use>``'s ``width``/``height`` when it has them.
    """
    attrs = {k: v for k, v in use.attrib.items() if k not in ("x", "y", "width", "height", *HREF_KEYS)}
    x = parse_length(use.get("x"), viewport[0]) or 0.0
    y = parse_length(use.get("y"), viewport[1]) or 0.0
    kind = local_tag(target)
    if kind == "symbol":
        keep = {k: v for k, v in target.attrib.items() if k not in ("x", "y", "width", "height", "transform",
                                                                     "refX", "refY")}
        body = ET.Element(f"{{{SVG_NS}}}svg", keep)
        body.set("width", use.get("width", "100%"))
        body.set("height", use.get("height", "100%"))
        body.extend(copy.deepcopy(c) for c in target)
        body.text = target.text
    else:
        body = copy.deepcopy(target)
        if kind == "svg":
            for key in ("width", "height"):
                if use.get(key) is not None:
                    body.set(key, use.get(key, ""))
    attrs["transform"] = (attrs.get("transform", "") + " " + _matrix_text(translate(x, y))).strip()
    group = ET.Element(f"{{{SVG_NS}}}g", attrs)
    group.append(body)
    return group


@dataclass
class SvgSource:
    """The sanitised, ``<use>``-inlined source document of an SVG clipart.

    Attributes
    ----------
    root : xml.etree.ElementTree.Element
        The document (never rendered as is: see :meth:`canvas_document`).
    canvas : np.ndarray
        ``(3, 3)`` map from root user units (root ``transform`` applied) to canvas pixels.
    root_transform : np.ndarray
        ``(3, 3)`` the root element's own ``transform`` (SVG 2), identity if none.
    elements : list of Element
        The element of ``root`` that draws each shape, in shape order.
    matrices : list of np.ndarray
        ``(3, 3)`` per shape: the element's user units (own transform
        included) → canvas pixels.
    element_matrices : dict of int to np.ndarray
        ``id(element)`` → the same map for every drawn element of ``root``
        (groups too), its own transform included.
    rules : list of CssRule
        The document's simple-selector style rules.
    """

    root: ET.Element
    canvas: np.ndarray
    root_transform: np.ndarray
    elements: list[ET.Element] = field(default_factory=list)
    matrices: list[np.ndarray] = field(default_factory=list)
    element_matrices: dict[int, np.ndarray] = field(default_factory=dict)
    rules: list[CssRule] = field(default_factory=list)

    def parents(self) -> dict[int, ET.Element]:
        """``id(element)`` → its parent, for every element of :attr:`root` but the root."""
        return {id(c): p for p in self.root.iter() for c in p}

    def shapes_under(self, parents: dict[int, ET.Element] | None = None) -> dict[int, list[int]]:
        """``id(element)`` → the indices of the shapes it draws itself or through its descendants.

        ``parents`` is :meth:`parents` when the caller has it already.
        """
        parent = self.parents() if parents is None else parents
        under: dict[int, list[int]] = {}
        for k, el in enumerate(self.elements):
            node: ET.Element | None = el
            while node is not None:
                under.setdefault(id(node), []).append(k)
                node = parent.get(id(node))
        return under

    def canvas_document(self, size: int, root: ET.Element | None = None) -> ET.Element:
        """A copy of ``root`` (default :attr:`root`) whose viewport is the ``size × size`` canvas."""
        doc = copy.deepcopy(self.root if root is None else root)
        inv = np.linalg.inv(self.canvas)
        x0, y0 = inv[0, 2], inv[1, 2]
        side = size * inv[0, 0]
        doc.set("viewBox", " ".join(fmt(float(v)) for v in (x0, y0, side, side)))
        doc.set("width", str(int(size)))
        doc.set("height", str(int(size)))
        for key in ("preserveAspectRatio", "x", "y"):
            doc.attrib.pop(key, None)
        if doc.get("transform") is not None:
            text = doc.attrib.pop("transform")
            group = ET.Element(f"{{{SVG_NS}}}g", {"transform": text})
            children = list(doc)
            for c in children:
                doc.remove(c)
            group.extend(children)
            doc.append(group)
        return doc

    def render(self, size: int, supersample: int, hidden: set[int] | None = None) -> np.ndarray:
        """Texture of the document at ``size * supersample`` px, shapes in ``hidden`` left out.

        Returns
        -------
        np.ndarray
            ``(N, N, 4)`` float32 premultiplied RGBA in [0, 1].
        """
        root = self.root
        if hidden:
            root = copy.deepcopy(self.root)
            twins = dict(zip((id(e) for e in self.root.iter()), root.iter()))
            for k in hidden:
                el = twins[id(self.elements[k])]
                el.set("style", (el.get("style", "") + ";opacity:0").lstrip(";"))
        n = int(size) * int(supersample)
        return render_svg_string(to_string(self.canvas_document(size, root)), n, n)


def to_string(root: ET.Element) -> str:
    """Serialise an element tree as SVG text."""
    return ET.tostring(root, encoding="unicode")
