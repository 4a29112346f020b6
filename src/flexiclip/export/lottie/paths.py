"""SVG path commands → Lottie cubic Bezier subpaths, as index maps into a shape's points.

A Lottie Bezier (``{"c", "v", "i", "o"}``) lists vertices with *in* and *out*
tangents relative to each vertex. A shape's commands (``"MLQCZ"``, see
``flexiclip.svg.shape.COMMAND_POINTS``) fix, once for all frames, which of
the shape's points is each vertex and which control point each tangent points
to; every frame then just gathers its moved points:

* ``L``: a vertex with zero tangents (a straight segment);
* ``C c1 c2 p``: the previous vertex's out tangent ``c1 − p_prev``, the new
  vertex's in tangent ``c2 − p``;
* ``Q q p``: degree elevation, tangents ``2/3 (q − p_prev)`` and ``2/3 (q − p)``
  (exact: the cubic *is* the quadratic);
* ``Z``: a closed subpath; when the last vertex sits on the first (a closing
  curve), the two are merged and the first vertex takes the last one's in tangent.

Arcs and basic shapes already arrive as cubics from the clipart loader.
:func:`path_property` then keyframes a subpath over the frames' points.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from flexiclip.export.lottie.paint import keyframed, rounded
from flexiclip.svg.shape import COMMAND_POINTS

#: Rest points at most this far apart (px, in each coordinate) are the same vertex when closing a subpath.
MERGE_TOLERANCE = 1e-7


@dataclass(frozen=True)
class BezierTopology:
    """One Lottie subpath as indices into its shape's ``(P, 2)`` points.

    Attributes
    ----------
    vertex : np.ndarray
        ``(n,)`` int64 index of each vertex's point.
    in_ref, out_ref : np.ndarray
        ``(n,)`` int64 index of the control point each tangent points to.
    in_weight, out_weight : np.ndarray
        ``(n,)`` float64: tangent ``= weight · (points[ref] − points[vertex])``
        (0 for straight segments, 1 for cubics, 2/3 for quadratics).
    closed : bool
        Whether the subpath ends with ``Z``.
    """

    vertex: np.ndarray
    in_ref: np.ndarray
    in_weight: np.ndarray
    out_ref: np.ndarray
    out_weight: np.ndarray
    closed: bool

    def evaluate(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vertices, in and out tangents ``(..., n, 2)`` from points ``(..., P, 2)``."""
        p = np.asarray(points, dtype=np.float64)
        v = p[..., self.vertex, :]
        tin = self.in_weight[:, None] * (p[..., self.in_ref, :] - v)
        tout = self.out_weight[:, None] * (p[..., self.out_ref, :] - v)
        return v, tin, tout


class _Builder:
    def __init__(self, start: int) -> None:
        self.vertex = [start]
        self.in_ref = [start]
        self.in_w = [0.0]
        self.out_ref = [start]
        self.out_w = [0.0]

    def segment(self, out_ref: int, out_w: float, end: int, in_ref: int, in_w: float) -> None:
        self.out_ref[-1], self.out_w[-1] = out_ref, out_w
        self.vertex.append(end)
        self.in_ref.append(in_ref)
        self.in_w.append(in_w)
        self.out_ref.append(end)
        self.out_w.append(0.0)

    def finish(self, closed: bool, rest: np.ndarray) -> BezierTopology | None:
        if closed and len(self.vertex) > 1:
            first, last = self.vertex[0], self.vertex[-1]
            if float(np.abs(rest[first] - rest[last]).max()) <= MERGE_TOLERANCE:
                self.in_ref[0], self.in_w[0] = self.in_ref[-1], self.in_w[-1]
                for lst in (self.vertex, self.in_ref, self.in_w, self.out_ref, self.out_w):
                    lst.pop()
        if len(self.vertex) < 2:  # a lone moveto draws nothing
            return None
        as_int = lambda x: np.asarray(x, dtype=np.int64)  # noqa: E731
        return BezierTopology(as_int(self.vertex), as_int(self.in_ref), np.asarray(self.in_w),
                              as_int(self.out_ref), np.asarray(self.out_w), closed)


def bezier_topology(commands: str, rest_points: np.ndarray) -> list[BezierTopology]:
    """The Lottie subpaths of one shape.

    Parameters
    ----------
    commands : str
        Absolute commands from ``"MLQCZ"``, each subpath starting with ``M``.
    rest_points : np.ndarray
        ``(P, 2)`` rest points (decide which closing vertices coincide; points
        bound to the same spot stay together under any deformation).

    Returns
    -------
    list of BezierTopology
        One per drawable subpath, in order; subpaths of a single point are dropped.

    Raises
    ------
    ValueError
        A command letter outside ``"MLQCZ"``, a drawing command before any ``M``,
        or a point count that does not match the commands.
    """
    rest = np.asarray(rest_points, dtype=np.float64)
    unknown = set(commands) - set(COMMAND_POINTS)
    if unknown:
        raise ValueError(f"unsupported path commands {sorted(unknown)}")
    need = sum(COMMAND_POINTS[c] for c in commands)
    if rest.shape != (need, 2):
        raise ValueError(f"commands need {need} points, got shape {rest.shape}")
    out: list[BezierTopology] = []
    cur: _Builder | None = None
    i = 0
    for c in commands:
        if c == "M":
            if cur is not None and (sub := cur.finish(False, rest)) is not None:
                out.append(sub)
            cur = _Builder(i)
        elif c == "Z":
            if cur is not None and (sub := cur.finish(True, rest)) is not None:
                out.append(sub)
            cur = None
        else:
            if cur is None:
                raise ValueError(f"path command {c!r} before any M")
            prev = cur.vertex[-1]
            if c == "L":
                cur.segment(prev, 0.0, i, i, 0.0)
            elif c == "Q":
                cur.segment(i, 2.0 / 3.0, i + 1, i, 2.0 / 3.0)
            else:  # "C"
                cur.segment(i, 1.0, i + 2, i + 1, 1.0)
        i += COMMAND_POINTS[c]
    if cur is not None and (sub := cur.finish(False, rest)) is not None:
        out.append(sub)
    return out


def path_property(sub: BezierTopology, points: np.ndarray, precision: int,
                  closed: bool | None = None) -> dict[str, Any]:
    """A Lottie Bezier property keyframed over frames; static when the subpath never moves.

    Parameters
    ----------
    sub : BezierTopology
        The subpath.
    points : np.ndarray
        ``(N, P, 2)`` its shape's points per frame.
    precision : int
        Decimal places of the coordinates.
    closed : bool, optional
        Override of ``sub.closed`` (a clip region closes every subpath).
    """
    v, tin, tout = (rounded(x, precision) for x in sub.evaluate(points))
    c = sub.closed if closed is None else closed
    return keyframed([{"c": c, "v": v[k], "i": tin[k], "o": tout[k]} for k in range(len(v))], wrap=True)


def path_item(sub: BezierTopology, points: np.ndarray, precision: int, name: str) -> dict[str, Any]:
    """A Lottie path (``sh``) of :func:`path_property`, named ``name``."""
    return {"ty": "sh", "nm": name, "ks": path_property(sub, points, precision)}
