"""Filtered parts carry their filter's user space with them in vector frames.

A filter works in the user space of the element it is on: a drop shadow's
``feOffset dx dy``, a blur's deviation and a user-unit filter region are
lengths in that space. Rewriting only the geometry of a moved part would leave
them fixed to the page (a shadow that keeps pointing down-right while its arm
turns). So a filtered element whose shapes move gets, per frame, a
``transform`` that moves its whole user space by ``A``, the least-squares
affine fit of the deformation of the shapes under it
(:func:`~flexiclip.export.shape_affine_fit.shape_affine_fit`), and the shapes
under it are written in that moved space (their data carries only the residual,
non-affine motion). Formally, for a filtered element with user units → canvas
``M`` and own transform ``T``, parent ``P = M · T⁻¹`` and the moved space of a
filtered ancestor ``B`` (identity if none), its transform becomes
``(B · P)⁻¹ · A · M`` and every element under it (itself included) is drawn
with ``A`` in front of its matrix. At the rest pose ``A`` is the identity and
nothing changes.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

import numpy as np

from flexiclip.export.shape_affine_fit import homogeneous, shape_affine_fit
from flexiclip.svg.geometry import parse_transform
from flexiclip.svg.shape import SvgShape
from flexiclip.svg.source import SvgSource
from flexiclip.svg.style import parse_declarations

#: Largest entry of ``A − I`` (linear part) and translation (px) still treated as "not moved".
IDENTITY_TOL = 1e-6


def is_moved(a: np.ndarray) -> bool:
    """Whether a ``(3, 3)`` affine map differs from the identity (beyond :data:`IDENTITY_TOL`)."""
    return bool(np.abs(a[:2, :2] - np.eye(2)).max() > IDENTITY_TOL or np.abs(a[:2, 2]).max() > 100 * IDENTITY_TOL)


def has_filter(el: ET.Element) -> bool:
    """Whether an element's ``filter`` (``style=`` or attribute) is set to something other than ``none``."""
    value = parse_declarations(el.get("style", "")).get("filter", el.get("filter"))
    return value is not None and value.strip().lower() not in ("", "none")


def filter_frames(source: SvgSource, shapes: Sequence[SvgShape], points: Sequence[np.ndarray]
                  ) -> tuple[dict[int, np.ndarray], list[tuple[int, np.ndarray]]]:
    """Moved user spaces of filtered elements.

    Parameters
    ----------
    source : SvgSource
        The clipart's source document.
    shapes : sequence of SvgShape
        Its shapes (rest points).
    points : sequence of np.ndarray
        ``(N, P_k, 2)`` moved canvas points of shape ``k`` per frame.

    Returns
    -------
    tuple
        ``pre``: ``id(element)`` → ``(N, 3, 3)`` canvas map ``A`` put in front of
        the element's matrix, for every element under (or being) a moved
        filtered element; ``hosts``: ``(id(element), (N, 3, 3) transform)`` of
        each moved filtered element, in document order.
    """
    parents = source.parents()
    under = source.shapes_under(parents)
    pre: dict[int, np.ndarray] = {}
    hosts: list[tuple[int, np.ndarray]] = []
    for el in source.root.iter():  # document order: an ancestor before its descendants
        key = id(el)
        parent = parents.get(key)
        inherited = pre.get(id(parent)) if parent is not None else None
        ks = under.get(key)
        if ks and el is not source.root and key in source.element_matrices and has_filter(el):
            rest = np.concatenate([shapes[k].points for k in ks])
            if len(rest):
                moved = np.concatenate([np.asarray(points[k], dtype=np.float64) for k in ks], axis=-2)
                a = homogeneous(shape_affine_fit(rest, moved))
                if any(is_moved(x) for x in a):
                    m = source.element_matrices[key]
                    p = m @ np.linalg.inv(parse_transform(el.get("transform")))
                    b = np.eye(3) if inherited is None else inherited
                    hosts.append((key, np.linalg.inv(b @ p) @ a @ m))
                    inherited = a
        if inherited is not None:
            pre[key] = inherited
    return pre, hosts
