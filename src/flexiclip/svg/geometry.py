"""SVG geometry → absolute ``M L Q C Z`` commands with their points.

Path data is parsed with ``svgelements`` (which already turns H/V/S/T and
relative commands into absolute segments); elliptical arcs become cubic
Béziers (at most 30° each). Basic shapes are built here directly with the
standard ``4/3 (√2 − 1)`` quarter-ellipse cubics.
"""

from __future__ import annotations

import logging
import math
import re

import numpy as np
import svgelements as se

logger = logging.getLogger(__name__)

#: Control-point factor of a cubic quarter circle.
KAPPA = 4.0 / 3.0 * (math.sqrt(2.0) - 1.0)

Commands = tuple[str, list[tuple[float, float]]]


def _pt(p: se.Point) -> tuple[float, float]:
    return (float(p.x), float(p.y))


def path_commands(d: str, name: str = "SVG") -> Commands:
    """Commands and points of an SVG path ``d`` string (user units, untransformed).

    A malformed ``d`` keeps the segments before the error (as browsers do).
    After ``Z`` a subpath that continues without ``M`` gets an explicit ``M``
    at the closed subpath's start, so every subpath starts with ``M``.

    Returns
    -------
    tuple
        ``(commands, points)``, ``points`` a list of ``(x, y)`` with one entry
        per point consumed by the commands.
    """
    path = se.Path()
    if d.strip() and d.strip()[0] not in "Mm":
        logger.warning("%s: path data %r… does not start with a moveto; nothing drawn", name, d[:40])
        return "", []
    try:
        path.parse(d)
    except (ValueError, TypeError, IndexError, ZeroDivisionError, OverflowError):  # the last two: extreme arcs
        logger.warning("%s: malformed path data %r…; drawing the part before the error", name, d[:40])
    cmds: list[str] = []
    pts: list[tuple[float, float]] = []
    open_subpath = False  # a subpath is started (after M, before Z)
    for seg in path:
        if isinstance(seg, se.Move):
            cmds.append("M")
            pts.append(_pt(seg.end))
            open_subpath = True
            continue
        if not open_subpath:
            if seg.start is None:
                continue
            cmds.append("M")
            pts.append(_pt(seg.start))
            open_subpath = True
        if isinstance(seg, se.Close):
            cmds.append("Z")
            open_subpath = False
        elif isinstance(seg, se.Line):
            cmds.append("L")
            pts.append(_pt(seg.end))
        elif isinstance(seg, se.QuadraticBezier):
            cmds.append("Q")
            pts += [_pt(seg.control), _pt(seg.end)]
        elif isinstance(seg, se.CubicBezier):
            cmds.append("C")
            pts += [_pt(seg.control1), _pt(seg.control2), _pt(seg.end)]
        elif isinstance(seg, se.Arc):
            if seg.start == seg.end:
                continue  # zero-length arc: omitted (SVG implementation notes F.6.2)
            try:
                cubics = list(seg.as_cubic_curves())
            except (ValueError, ZeroDivisionError, OverflowError):  # radii too small / too large for floats
                logger.warning("%s: arc to %s cannot be converted (radii out of range); drawn as a straight line",
                               name, _pt(seg.end))
                cubics = []
            if not cubics:  # rx or ry = 0: a straight line
                cmds.append("L")
                pts.append(_pt(seg.end))
            for c in cubics:
                cmds.append("C")
                pts += [_pt(c.control1), _pt(c.control2), _pt(c.end)]
    return "".join(cmds), pts


def ellipse_commands(cx: float, cy: float, rx: float, ry: float) -> Commands:
    """A closed ellipse as four cubics, starting at ``(cx + rx, cy)`` towards ``+y``."""
    if rx <= 0 or ry <= 0:
        return "", []
    kx, ky = KAPPA * rx, KAPPA * ry
    pts = [
        (cx + rx, cy),
        (cx + rx, cy + ky), (cx + kx, cy + ry), (cx, cy + ry),
        (cx - kx, cy + ry), (cx - rx, cy + ky), (cx - rx, cy),
        (cx - rx, cy - ky), (cx - kx, cy - ry), (cx, cy - ry),
        (cx + kx, cy - ry), (cx + rx, cy - ky), (cx + rx, cy),
    ]  # fmt: skip
    return "MCCCCZ", pts


def rect_commands(x: float, y: float, w: float, h: float, rx: float = 0.0, ry: float = 0.0) -> Commands:
    """A closed rectangle with optional rounded corners (radii clamped to half the sides)."""
    if w <= 0 or h <= 0:
        return "", []
    rx, ry = min(max(rx, 0.0), w / 2.0), min(max(ry, 0.0), h / 2.0)
    if rx == 0 or ry == 0:
        return "MLLLZ", [(x, y), (x + w, y), (x + w, y + h), (x, y + h)]
    kx, ky = KAPPA * rx, KAPPA * ry
    r, b = x + w, y + h
    pts = [
        (x + rx, y), (r - rx, y),
        (r - rx + kx, y), (r, y + ry - ky), (r, y + ry), (r, b - ry),
        (r, b - ry + ky), (r - rx + kx, b), (r - rx, b), (x + rx, b),
        (x + rx - kx, b), (x, b - ry + ky), (x, b - ry), (x, y + ry),
        (x, y + ry - ky), (x + rx - kx, y), (x + rx, y),
    ]  # fmt: skip
    return "MLCLCLCLCZ", pts


def poly_commands(coords: list[float], closed: bool) -> Commands:
    """``polyline`` / ``polygon`` from a flat coordinate list (an odd last number is dropped)."""
    n = len(coords) // 2
    if n == 0:
        return "", []
    pts = [(coords[2 * i], coords[2 * i + 1]) for i in range(n)]
    return "M" + "L" * (n - 1) + ("Z" if closed else ""), pts


def parse_transform(text: str | None, name: str = "SVG") -> np.ndarray:
    """``(3, 3)`` homogeneous matrix of an SVG ``transform`` list (identity if absent).

    A malformed transform is ignored with a warning, as browsers do.
    """
    out = np.eye(3)
    if text is None or not text.strip() or text.strip().lower() == "none":
        return out
    try:
        m = se.Matrix(text)
    except (ValueError, IndexError, TypeError):
        logger.warning("%s: ignoring malformed transform %r", name, text[:60])
        return out
    out[:2] = [[m.a, m.c, m.e], [m.b, m.d, m.f]]
    if not np.isfinite(out).all():
        logger.warning("%s: ignoring non-finite transform %r", name, text[:60])
        return np.eye(3)
    return out


def translate(tx: float, ty: float) -> np.ndarray:
    """``(3, 3)`` translation matrix."""
    return np.array([[1.0, 0.0, tx], [0.0, 1.0, ty], [0.0, 0.0, 1.0]])


def fit_viewbox(viewbox: tuple[float, float, float, float], width: float, height: float,
                aspect: str | None = None) -> np.ndarray:
    """``(3, 3)`` map of a view box into a ``width × height`` viewport.

    ``aspect`` is a ``preserveAspectRatio`` value (default ``xMidYMid meet``):
    ``none`` stretches, ``meet`` / ``slice`` fit inside / cover, aligned by
    ``x{Min,Mid,Max}Y{Min,Mid,Max}``.
    """
    x, y, w, h = viewbox
    words = (aspect or "").split()
    align = words[0] if words else "xMidYMid"
    if align == "none":
        return np.array([[width / w, 0.0, -width / w * x], [0.0, height / h, -height / h * y], [0.0, 0.0, 1.0]])
    if not re.fullmatch(r"x(Min|Mid|Max)Y(Min|Mid|Max)", align):
        align = "xMidYMid"
    s = max(width / w, height / h) if len(words) > 1 and words[1] == "slice" else min(width / w, height / h)
    share = {"Min": 0.0, "Mid": 0.5, "Max": 1.0}
    fx, fy = share[align[1:4]], share[align[5:8]]
    return np.array(
        [[s, 0.0, fx * (width - s * w) - s * x], [0.0, s, fy * (height - s * h) - s * y], [0.0, 0.0, 1.0]]
    )


def curve_bounds(commands: str, points: np.ndarray, samples: int = 16) -> np.ndarray | None:
    """Axis-aligned bounds ``[xmin, ymin, xmax, ymax]`` of the drawn curves.

    Curves are sampled at ``samples + 1`` parameters (anchors exactly), so the
    result is within a fraction of a pixel of the tight box; ``None`` when
    there are no points.
    """
    if len(points) == 0:
        return None
    t = np.linspace(0.0, 1.0, samples + 1)[:, None]
    chunks: list[np.ndarray] = []
    i = 0
    cur = points[0]
    for c in commands:
        if c in "ML":
            cur = points[i]
            chunks.append(cur[None])
            i += 1
        elif c == "Q":
            p1, p2 = points[i], points[i + 1]
            chunks.append((1 - t) ** 2 * cur + 2 * (1 - t) * t * p1 + t**2 * p2)
            cur = p2
            i += 2
        elif c == "C":
            p1, p2, p3 = points[i], points[i + 1], points[i + 2]
            chunks.append((1 - t) ** 3 * cur + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t**2 * p2 + t**3 * p3)
            cur = p3
            i += 3
    allp = np.concatenate(chunks, axis=0)
    return np.concatenate([allp.min(axis=0), allp.max(axis=0)])
