"""Readers for AniClipart-style rig files.

AniClipart ships a rig as three files beside the clipart:

* ``NAME_keypoint.svg`` / ``NAME_keypoint_scaled.svg``: one ``<circle>`` per
  keypoint; document order is the keypoint index. Circles inside an XML
  comment are not part of the document and are therefore dropped.
* ``NAME_skeleton.txt``: one edge ``i j`` per line, 0-based keypoint indices.
* ``NAME_layer.json`` (optional): a list of layers, each
  ``{"path_index": [...], "layer": name, "control_index": [...]}`` with
  **1-based** path and keypoint indices.

All readers return 0-based indices and canvas-pixel coordinates.
"""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import svgelements

from flexiclip.errors import InputError, RigError
from flexiclip.rig.rig import Layer
from flexiclip.svg.canvas import apply_affine, viewbox_to_canvas
from flexiclip.svg.security import parse_svg_safely, read_svg_bytes

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_LENGTH = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(px)?\s*$")
_SKIP_SUBTREES = ("defs", "symbol", "clipPath", "mask", "pattern", "marker")


def read_keypoint_svg(path: Path, size: int) -> np.ndarray:
    """Keypoints of an AniClipart keypoint SVG, in canvas pixels.

    The file's own ``viewBox`` (or its ``width``/``height`` when it has none)
    is mapped onto the ``size``-pixel canvas with
    :func:`flexiclip.svg.canvas.viewbox_to_canvas`, so the 512-px
    ``NAME_keypoint.svg`` and the 256-px ``NAME_keypoint_scaled.svg`` give the
    same canvas points. ``transform`` attributes on the circles and their
    ancestor groups are applied.

    Parameters
    ----------
    path : Path
        The keypoint SVG.
    size : int
        Canvas side in pixels.

    Returns
    -------
    np.ndarray
        ``(M, 2)`` float64 circle centres in document order.

    Raises
    ------
    InputError
        If the file is missing, unsafe or not SVG.
    RigError
        If it has no ``<circle>`` or a circle's centre is not a number.
    """
    path = Path(path)
    root = parse_svg_safely(read_svg_bytes(path), name=path.name)
    to_canvas = viewbox_to_canvas(_document_box(root, path.name), size)
    centres: list[np.ndarray] = []
    _collect_circles(root, np.eye(3), centres, path.name)
    if not centres:
        raise RigError(f"{path.name}: no <circle> keypoints found (one circle per keypoint, in index order)")
    return apply_affine(to_canvas, np.stack(centres))


def read_skeleton_txt(path: Path, num_keypoints: int) -> np.ndarray:
    """Skeleton edges of an AniClipart ``NAME_skeleton.txt``.

    Parameters
    ----------
    path : Path
        Text file with one edge ``i j`` per line (0-based keypoint indices,
        separated by whitespace or a comma). Blank lines and ``#`` comments
        are ignored.
    num_keypoints : int
        Number of keypoints ``M``; every index must be in ``[0, M)``.

    Returns
    -------
    np.ndarray
        ``(E, 2)`` int64 edges in file order (``(0, 2)`` for an empty file).

    Raises
    ------
    InputError
        If the file is missing or not text.
    RigError
        If a line is not two integers or names a keypoint that does not exist.
    """
    text = _read_text(path)
    edges: list[tuple[int, int]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.replace(",", " ").split()
        if len(parts) != 2 or not all(re.fullmatch(r"[-+]?\d+", p) for p in parts):
            raise RigError(
                f"{Path(path).name} line {lineno}: expected two keypoint indices 'i j', got {raw.strip()[:40]!r}"
            )
        i, j = int(parts[0]), int(parts[1])
        for k in (i, j):
            if not 0 <= k < num_keypoints:
                raise RigError(
                    f"{Path(path).name} line {lineno}: keypoint index {k} does not exist "
                    f"(the rig has {num_keypoints} keypoints, indices 0..{num_keypoints - 1})"
                )
        edges.append((i, j))
    return np.asarray(edges, dtype=np.int64).reshape(-1, 2)


def read_layer_json(path: Path, num_shapes: int, num_keypoints: int) -> list[Layer]:
    """Layers of an AniClipart ``NAME_layer.json``, converted to 0-based indices.

    Parameters
    ----------
    path : Path
        JSON list of ``{"path_index": [...], "layer": name, "control_index": [...]}``
        objects with 1-based path indices (document order of the clipart's
        shapes) and 1-based keypoint indices. ``"layer"`` may be omitted
        (the name becomes ``layer_<n>``); the index lists may not.
    num_shapes : int
        Number of shapes in the clipart; path indices must be in ``[1, num_shapes]``.
    num_keypoints : int
        Number of keypoints; control indices must be in ``[1, num_keypoints]``.

    Returns
    -------
    list[Layer]
        In file order, with 0-based ``shape_ids`` and ``keypoint_ids``.

    Raises
    ------
    InputError
        If the file is missing.
    RigError
        If the JSON is malformed, an index list is missing or an index is out of range.
    """
    name = Path(path).name
    try:
        data = json.loads(_read_text(path))
    except json.JSONDecodeError as exc:
        raise RigError(f"{name}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(data, list) or not data:
        raise RigError(f"{name}: expected a non-empty JSON list of layers")
    layers: list[Layer] = []
    for n, entry in enumerate(data):
        if not isinstance(entry, dict):
            raise RigError(f"{name}: layer {n} is not a JSON object")
        for key in ("path_index", "control_index"):
            if key not in entry:
                raise RigError(f"{name}: layer {n} has no {key!r} key (AniClipart layer format)")
        shape_ids = _one_based(entry["path_index"], num_shapes, f"{name}: layer {n} path_index", "shapes")
        keypoint_ids = _one_based(
            entry["control_index"], num_keypoints, f"{name}: layer {n} control_index", "keypoints"
        )
        layer_name = entry.get("layer", f"layer_{n}")
        if not isinstance(layer_name, str):
            raise RigError(f"{name}: layer {n} name must be a string")
        layers.append(Layer(name=layer_name, shape_ids=shape_ids, keypoint_ids=keypoint_ids))
    return layers


# --------------------------------------------------------------------------- helpers


def _read_text(path: Path) -> str:
    """UTF-8 text of ``path``; missing or binary files raise :class:`InputError`."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"file not found: {path}")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{path.name}: not a UTF-8 text file") from None


def _one_based(values: object, count: int, where: str, what: str) -> list[int]:
    """Convert a JSON list of 1-based indices in ``[1, count]`` to 0-based ints."""
    if not isinstance(values, list):
        raise RigError(f"{where} must be a list of 1-based indices")
    out: list[int] = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int):
            raise RigError(f"{where}: {v!r} is not an integer index")
        if not 1 <= v <= count:
            raise RigError(f"{where}: index {v} is out of range (1-based, the clipart has {count} {what})")
        out.append(v - 1)
    return out


def _local(tag: object) -> str:
    return str(tag).rsplit("}", 1)[-1]


def _length(value: str | None) -> float | None:
    """A plain or ``px`` length as float; ``None`` when absent or in other units."""
    if value is None:
        return None
    m = _LENGTH.match(value)
    return float(m.group(1)) if m else None


def _document_box(root: ET.Element, name: str) -> tuple[float, float, float, float]:
    """``(x, y, w, h)`` of the document: its ``viewBox``, else ``width``/``height``."""
    vb = root.get("viewBox")
    if vb is not None:
        nums = [float(t) for t in _NUMBER.findall(vb)]
        if len(nums) == 4 and nums[2] > 0 and nums[3] > 0 and np.isfinite(nums).all():
            return nums[0], nums[1], nums[2], nums[3]
        raise RigError(f"{name}: invalid viewBox {vb[:40]!r}")
    w, h = _length(root.get("width")), _length(root.get("height"))
    if w and h and w > 0 and h > 0:
        return 0.0, 0.0, w, h
    raise RigError(f"{name}: keypoint SVG needs a viewBox or width/height in px to map it onto the canvas")


def _transform(el: ET.Element, name: str) -> np.ndarray:
    """``(3, 3)`` matrix of the element's own ``transform`` attribute."""
    t = el.get("transform")
    if not t:
        return np.eye(3)
    try:
        m = svgelements.Matrix(t)
    except Exception:  # svgelements raises assorted errors on garbage
        raise RigError(f"{name}: cannot parse transform {t[:40]!r}") from None
    return np.array([[m.a, m.c, m.e], [m.b, m.d, m.f], [0.0, 0.0, 1.0]])


def _collect_circles(el: ET.Element, parent: np.ndarray, out: list[np.ndarray], name: str) -> None:
    """Append the centres of all rendered ``<circle>`` elements under ``el`` in document order."""
    for child in el:
        tag = _local(child.tag)
        if tag in _SKIP_SUBTREES:
            continue
        matrix = parent @ _transform(child, name)
        if tag == "circle":
            cx, cy = _length(child.get("cx") or "0"), _length(child.get("cy") or "0")
            if cx is None or cy is None:
                raise RigError(f"{name}: circle {len(out)} has a non-numeric centre (plain or px numbers only)")
            if not np.isfinite([cx, cy]).all():
                raise RigError(f"{name}: circle {len(out)} has a non-finite centre")
            out.append(apply_affine(matrix, np.array([cx, cy])))
        else:
            _collect_circles(child, matrix, out, name)
