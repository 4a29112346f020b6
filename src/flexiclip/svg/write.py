"""Writing ``SvgShape`` geometry back out as SVG markup."""

from __future__ import annotations

from collections.abc import Sequence
from xml.sax.saxutils import quoteattr

import numpy as np

from flexiclip.svg.names import SVG_NS
from flexiclip.svg.shape import COMMAND_POINTS, SvgShape


def path_data(commands: str, points: np.ndarray, precision: int = 3) -> str:
    """SVG path ``d`` string from command letters and their points.

    Parameters
    ----------
    commands : str
        Command letters from ``"MLQCZ"``.
    points : np.ndarray
        ``(P, 2)`` points consumed in order (``COMMAND_POINTS`` per command).
    precision : int
        Decimal places written.

    Returns
    -------
    str
        e.g. ``"M 1 2 C 3 4 5 6 7 8 Z"``; the same ``commands`` always give the
        same token structure, so strings of different frames can be interpolated.
    """
    pts = np.asarray(points, dtype=np.float64)
    need = sum(COMMAND_POINTS[c] for c in commands)
    if pts.shape != (need, 2):
        raise ValueError(f"commands {commands[:20]!r}... need {need} points, got shape {pts.shape}")
    fmt = f"{{:.{precision}f}}".format
    numbers: list[str] = []
    for value in pts.ravel().tolist():  # Python floats: formatted twice as fast as NumPy's
        text = fmt(value)
        if "." in text:
            text = text.rstrip("0").rstrip(".")
        numbers.append("0" if text in ("-0", "") else text)
    out: list[str] = []
    i = 0
    for c in commands:
        out.append(c)
        k = 2 * COMMAND_POINTS[c]
        out.extend(numbers[i : i + k])
        i += k
    return " ".join(out)


def shape_element(shape: SvgShape, points: np.ndarray | None = None, inner: str = "", precision: int = 3) -> str:
    """One ``<path>`` element with the shape's paint attributes (and optional children)."""
    d = path_data(shape.commands, shape.points if points is None else points, precision)
    attrs = "".join(f" {k}={quoteattr(str(v))}" for k, v in shape.attributes.items() if k != "d")
    if inner:
        return f"<path d={quoteattr(d)}{attrs}>{inner}</path>"
    return f"<path d={quoteattr(d)}{attrs}/>"


def shapes_to_svg_string(
    shapes: Sequence[SvgShape],
    size: int,
    points: Sequence[np.ndarray] | None = None,
    subset: Sequence[int] | None = None,
    precision: int = 3,
) -> str:
    """A standalone SVG document (``viewBox 0 0 size size``) drawing ``shapes``.

    Parameters
    ----------
    shapes : sequence of SvgShape
        Shapes in document (drawing) order.
    size : int
        Canvas side in pixels.
    points : sequence of np.ndarray, optional
        Replacement ``(P_k, 2)`` points per shape (e.g. deformed); defaults to
        each shape's own points.
    subset : sequence of int, optional
        Indices of the shapes to draw (kept in document order); all by default.
    precision : int
        Decimal places written for coordinates.
    """
    keep = range(len(shapes)) if subset is None else sorted(set(int(i) for i in subset))
    body = [
        shape_element(shapes[i], None if points is None else points[i], precision=precision)
        for i in keep
    ]
    return (
        f'<svg xmlns="{SVG_NS}" viewBox="0 0 {size} {size}" width="{size}" height="{size}">'
        + "".join(body)
        + "</svg>"
    )
