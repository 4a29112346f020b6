"""FlexiClip's own rig file, ``rig.json``.

Format (version 1)::

    {
      "format": "flexiclip-rig",
      "version": 1,
      "size": 256,
      "keypoints": [[x, y], ...],
      "edges": [[i, j], ...],
      "layers": [{"name": "layer_0", "shape_ids": [...], "keypoint_ids": [...]}],
      "names": [...], "parts": [...], "labels_uncertain": "..."
    }

Keypoints are canvas pixels on a ``size``-pixel canvas (x right, y down);
indices are 0-based. ``edges`` and ``layers`` may be empty or omitted; the
optional body labels (``names``, ``parts``, ``labels_uncertain``) are described
in :mod:`flexiclip.rig.label_json`.
Loading onto a canvas of another size rescales the keypoints by
``new_size / size``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, TypeGuard

import numpy as np

from flexiclip.errors import InputError, RigError
from flexiclip.rig.label_json import labels_from_dict, labels_to_dict
from flexiclip.rig.rig import Layer, Rig
from flexiclip.rig.validate import check_edges

FORMAT_NAME = "flexiclip-rig"
FORMAT_VERSION = 1


def rig_to_dict(rig: Rig, size: int) -> dict[str, Any]:
    """The JSON-ready dictionary of ``rig`` whose keypoints are pixels on a ``size`` canvas."""
    return {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "size": int(size),
        "keypoints": [[float(x), float(y)] for x, y in np.asarray(rig.keypoints, dtype=np.float64)],
        "edges": [[int(i), int(j)] for i, j in np.asarray(rig.edges, dtype=np.int64).reshape(-1, 2)],
        "layers": [
            {
                "name": str(layer.name),
                "shape_ids": [int(s) for s in layer.shape_ids],
                "keypoint_ids": [int(k) for k in layer.keypoint_ids],
            }
            for layer in rig.layers
        ],
        **labels_to_dict(rig),
    }


def save_rig_json(rig: Rig, path: Path, size: int) -> None:
    """Write ``rig`` to ``path`` in the ``flexiclip-rig`` format.

    Parameters
    ----------
    rig : Rig
        Keypoints ``(M, 2)`` in pixels of a ``size`` canvas, edges ``(E, 2)``, layers.
    path : Path
        Destination file (its folder must exist).
    size : int
        Canvas side the keypoints refer to; stored as ``"size"``.
    """
    Path(path).write_text(_format(rig_to_dict(rig, size)), encoding="utf-8")


def _format(data: dict[str, Any]) -> str:
    """JSON text with one keypoint, edge or layer per line (readable and diff-friendly)."""
    lines = []
    for key, value in data.items():
        if isinstance(value, list) and value:
            items = ",\n".join("    " + json.dumps(v, separators=(", ", ": ")) for v in value)
            lines.append(f"  {json.dumps(key)}: [\n{items}\n  ]")
        else:
            lines.append(f"  {json.dumps(key)}: {json.dumps(value)}")
    return "{\n" + ",\n".join(lines) + "\n}\n"


def load_rig_json(path: Path, size: int) -> Rig:
    """Read a ``flexiclip-rig`` file onto a ``size``-pixel canvas.

    Parameters
    ----------
    path : Path
        The ``rig.json`` file.
    size : int
        Canvas side in pixels; keypoints are rescaled from the file's ``size``.

    Returns
    -------
    Rig
        ``keypoints`` ``(M, 2)`` float64, ``edges`` ``(E, 2)`` int64,
        ``layers``, ``source="json"``. Layer shape indices are checked
        against the clipart later, by :func:`flexiclip.rig.validate.validate_rig`.

    Raises
    ------
    InputError
        If the file is missing.
    RigError
        If it is not JSON, not this format, a newer version, or malformed.
    """
    path = Path(path)
    name = path.name
    if not path.is_file():
        raise InputError(f"file not found: {path}")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise RigError(f"{name}: not a valid JSON rig file ({type(exc).__name__})") from None
    return rig_from_dict(data, size, name)


def rig_from_dict(data: object, size: int, name: str = "rig.json") -> Rig:
    """Build a :class:`Rig` from a parsed ``flexiclip-rig`` dictionary (see :func:`load_rig_json`)."""
    if not isinstance(data, dict):
        raise RigError(f"{name}: expected a JSON object with 'format': '{FORMAT_NAME}'")
    if data.get("format") != FORMAT_NAME:
        raise RigError(f"{name}: 'format' is {data.get('format')!r}, expected {FORMAT_NAME!r}")
    version = data.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise RigError(f"{name}: 'version' must be a positive integer")
    if version > FORMAT_VERSION:
        raise RigError(
            f"{name}: rig format version {version} is newer than this FlexiClip reads ({FORMAT_VERSION}); upgrade"
        )
    saved = data.get("size")
    if not _is_number(saved) or not saved > 0:
        raise RigError(f"{name}: 'size' must be the positive canvas size the keypoints refer to")
    kp_raw = data.get("keypoints")
    if not isinstance(kp_raw, list) or not all(
        isinstance(p, list) and len(p) == 2 and all(_is_number(c) for c in p) for p in kp_raw
    ):
        raise RigError(f"{name}: 'keypoints' must be a list of [x, y] number pairs")
    keypoints = np.asarray(kp_raw, dtype=np.float64).reshape(-1, 2) * (float(size) / float(saved))
    edges_raw = data.get("edges", [])
    if not isinstance(edges_raw, list) or not all(
        isinstance(e, list) and len(e) == 2 and all(_is_int(i) for i in e) for e in edges_raw
    ):
        raise RigError(f"{name}: 'edges' must be a list of [i, j] integer pairs (0-based keypoint indices)")
    edges = np.asarray(edges_raw, dtype=np.int64).reshape(-1, 2)
    check_edges(edges, keypoints.shape[0])
    layers_raw = data.get("layers", [])
    if not isinstance(layers_raw, list):
        raise RigError(f"{name}: 'layers' must be a list")
    layers = [_layer(entry, n, keypoints.shape[0], name) for n, entry in enumerate(layers_raw)]
    names, parts, uncertain = labels_from_dict(data, keypoints.shape[0], edges, name)
    return Rig(keypoints=keypoints, edges=edges, layers=layers, source="json", names=names, parts=parts,
               labels_uncertain=uncertain)


def _layer(entry: object, n: int, num_keypoints: int, name: str) -> Layer:
    """One layer entry → :class:`Layer`, checking keypoint indices against ``num_keypoints``."""
    if not isinstance(entry, dict):
        raise RigError(f"{name}: layer {n} must be an object with name, shape_ids, keypoint_ids")
    for key in ("shape_ids", "keypoint_ids"):
        ids = entry.get(key)
        if not isinstance(ids, list) or not all(_is_int(i) and i >= 0 for i in ids):
            raise RigError(f"{name}: layer {n} {key!r} must be a list of 0-based indices")
    bad = [k for k in entry["keypoint_ids"] if k >= num_keypoints]
    if bad:
        raise RigError(f"{name}: layer {n} keypoint index {bad[0]} is out of range ({num_keypoints} keypoints)")
    layer_name = entry.get("name", f"layer_{n}")
    if not isinstance(layer_name, str):
        raise RigError(f"{name}: layer {n} 'name' must be a string")
    return Layer(name=layer_name, shape_ids=list(entry["shape_ids"]), keypoint_ids=list(entry["keypoint_ids"]))


def _is_int(v: object) -> TypeGuard[int]:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: object) -> TypeGuard[float]:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
