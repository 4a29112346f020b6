"""Reading a finished FlexiClip run folder (see docs/contracts.md).

* ``trajectories.json`` — ``{"fps", "size", "keypoints": N×M×2}``; its presence
  is what makes a folder a run folder (:func:`~flexiclip.runs.layout.is_run_dir`).
* ``meshes.npz`` — ``vertices`` (N×V×2), ``faces`` (F×3), ``rest`` (V×2).
* ``mesh.npz`` — the rest mesh; its ``keypoint_ids`` (M,) index the vertices.
* ``frames/frame_<i>.png`` — rendered frames, ordered by the integer ``i``;
  transparent pixels are composited over white.
* ``config.yaml`` — the resolved config; its ``prompt``.

Every reader takes ``run_dir``, a run folder (:class:`~pathlib.Path`). Missing or
malformed optional parts raise :class:`ValueError` (the caller reports the metric
as skipped); a folder that is not a run, or a broken ``trajectories.json``, raises
:class:`flexiclip.errors.InputError`.
"""

from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from flexiclip.errors import InputError
from flexiclip.runs.layout import CONFIG, FRAMES, MESH, MESHES, TRAJECTORIES

_FRAME_NAME = re.compile(r"^frame_(\d+)\.png$")


def read_keypoints(run_dir: Path) -> np.ndarray:
    """Keypoint trajectories of a run, ``(N, M, 2)`` float64 canvas pixels.

    Raises
    ------
    flexiclip.errors.InputError
        When ``trajectories.json`` is not JSON or has no ``keypoints``.
    ValueError
        When ``keypoints`` is not a numeric ``N×M×2`` array.
    """
    path = run_dir / TRAJECTORIES
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{path} is not readable JSON ({exc}); rerun `flexiclip animate`") from exc
    if not isinstance(data, dict) or "keypoints" not in data:
        raise InputError(f"{path} has no 'keypoints' entry; rerun `flexiclip animate`")
    try:
        kp = np.asarray(data["keypoints"], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{TRAJECTORIES} keypoints are not an N×M×2 array ({exc})") from exc
    return kp


def _read_npz(path: Path, keys: tuple[str, ...], what: str) -> list[np.ndarray]:
    """The arrays ``keys`` of the ``.npz`` file ``path``; ``ValueError`` when missing or unreadable."""
    if not path.is_file():
        raise ValueError(f"{path.name}{what} not found in the run folder")
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in keys if k not in data.files]
            if missing:
                raise ValueError(f"{path.name} lacks {', '.join(missing)}")
            return [data[k] for k in keys]
    except (OSError, EOFError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{path.name} is not readable ({exc})") from exc


def read_meshes(run_dir: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-frame vertices ``(N, V, 2)``, faces ``(F, 3)`` and rest ``(V, 2)``.

    Raises
    ------
    ValueError
        When ``meshes.npz`` is missing, unreadable or lacks a key.
    """
    vertices, faces, rest = _read_npz(run_dir / MESHES, ("vertices", "faces", "rest"), "")
    return vertices, faces, rest


def read_final_keypoints(run_dir: Path) -> np.ndarray:
    """Keypoint vertices of the final meshes, ``(N, M, 2)``: ``meshes.npz`` vertices at ``mesh.npz`` keypoint_ids.

    These include the temporal correction ``J^R`` and the soft-constraint
    residual, which ``trajectories.json`` (the Bézier keypoints) cannot show.

    Raises
    ------
    ValueError
        When either file is missing or unreadable, or the ids do not fit.
    """
    vertices, _, _ = read_meshes(run_dir)
    (ids,) = _read_npz(run_dir / MESH, ("keypoint_ids",), " (with keypoint_ids)")
    ids = np.asarray(ids, dtype=np.int64)
    if vertices.ndim != 3 or ids.ndim != 1 or ids.size == 0 or ids.min() < 0 or ids.max() >= vertices.shape[1]:
        raise ValueError(f"{MESH} keypoint_ids do not index the vertices of {MESHES}")
    return vertices[:, ids].astype(np.float64)


def read_vertices(run_dir: Path, num_vertices: int) -> np.ndarray:
    """The final meshes' vertices ``(N, V, 2)`` float64, checked against the rest mesh's ``V``.

    Raises
    ------
    flexiclip.errors.InputError
        When ``meshes.npz`` is unusable, of another mesh, or not finite.
    """
    try:
        vertices, _, _ = read_meshes(run_dir)
    except ValueError as exc:
        raise InputError(f"{run_dir / MESHES} is not usable ({exc}); rerun `flexiclip animate`") from None
    v = np.asarray(vertices, dtype=np.float64)
    if v.ndim != 3 or v.shape[1:] != (num_vertices, 2) or v.shape[0] < 1:
        raise InputError(f"{run_dir}/{MESHES} holds vertices of shape {v.shape}, but {MESH} has "
                         f"{num_vertices} vertices; rerun `flexiclip animate`")
    if not np.isfinite(v).all():
        raise InputError(f"{run_dir}/{MESHES} holds NaN or infinite vertices; rerun `flexiclip animate`")
    return v


def read_rgb(path: Path) -> np.ndarray:
    """An image file (any Pillow reads) as ``(H, W, 3)`` uint8 RGB, transparency composited over white.

    Raises
    ------
    ValueError
        When the file is not a readable image.
    """
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            rgba = np.asarray(im.convert("RGBA"), dtype=np.float64)
    except (OSError, UnidentifiedImageError) as exc:
        raise ValueError(f"{path.name} is not a readable image ({exc})") from exc
    alpha = rgba[..., 3:] / 255.0
    rgb = rgba[..., :3] * alpha + 255.0 * (1.0 - alpha)
    return np.rint(rgb).astype(np.uint8)


def frame_paths(run_dir: Path) -> list[Path]:
    """``frames/frame_<i>.png`` files sorted by their integer index ``i`` (empty when there are none)."""
    folder = run_dir / FRAMES
    if not folder.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in folder.iterdir() if (m := _FRAME_NAME.match(p.name))]
    return [p for _, p in sorted(found)]


def read_frames(run_dir: Path) -> np.ndarray:
    """Rendered frames ``(N, H, W, 3)`` uint8 RGB.

    Raises
    ------
    ValueError
        When there are no frames, one is unreadable, or sizes differ.
    """
    paths = frame_paths(run_dir)
    if not paths:
        raise ValueError(f"no {FRAMES}/frame_*.png in the run folder")
    frames = [read_rgb(p) for p in paths]
    shapes = {f.shape for f in frames}
    if len(shapes) > 1:
        raise ValueError(f"frames have different sizes {sorted(shapes)}")
    return np.stack(frames)


def find_prompt(config: Any) -> str | None:
    """The first non-empty ``prompt`` string of a loaded config (``yaml.safe_load``): top level first,
    then nested sections, breadth first; None when there is none."""
    queue = [config]
    while queue:
        node = queue.pop(0)
        if isinstance(node, dict):
            value = node.get("prompt")
            if isinstance(value, str) and value.strip():
                return value
            queue.extend(v for v in node.values() if isinstance(v, dict))
    return None


def read_prompt(run_dir: Path) -> str:
    """The prompt stored in ``config.yaml``.

    Raises
    ------
    ValueError
        When ``config.yaml`` is missing, not YAML, or has no prompt.
    """
    import yaml

    path = run_dir / CONFIG
    if not path.is_file():
        raise ValueError(f"no prompt given and no {CONFIG} in the run folder")
    try:
        config = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ValueError(f"{CONFIG} is not readable YAML ({exc})") from exc
    prompt = find_prompt(config)
    if prompt is None:
        raise ValueError(f"no prompt given and {CONFIG} has no 'prompt'")
    return prompt
