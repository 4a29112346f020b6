"""Reading a FlexiClip run folder (see DESIGN.md, "Contracts").

* ``trajectories.json`` — ``{"fps", "size", "keypoints": N×M×2}``; its presence
  is what makes a folder a run folder.
* ``meshes.npz`` — ``vertices`` (N×V×2), ``faces`` (F×3), ``rest`` (V×2).
* ``frames/frame_<i>.png`` — rendered frames, ordered by the integer ``i``;
  transparent pixels are composited over white.
* ``config.yaml`` — the resolved config; its ``prompt``.

Missing or malformed optional parts raise :class:`ValueError` (the caller
reports the metric as skipped); a folder that is not a run, or a broken
``trajectories.json``, raises :class:`flexiclip.errors.InputError`.
"""

from __future__ import annotations

import json
import os
import re
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from flexiclip.errors import InputError

_FRAME_NAME = re.compile(r"^frame_(\d+)\.png$")


def is_run_dir(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a FlexiClip run folder (a folder with ``trajectories.json``).

    Parameters
    ----------
    path : str or PathLike

    Returns
    -------
    bool
    """
    p = Path(path)
    return p.is_dir() and (p / "trajectories.json").is_file()


def require_run_dir(path: str | os.PathLike[str]) -> Path:
    """Return ``path`` as a ``Path`` if it is a run folder, else raise.

    Parameters
    ----------
    path : str or PathLike

    Returns
    -------
    Path

    Raises
    ------
    flexiclip.errors.InputError
        ``"<path> is not a FlexiClip run folder (missing trajectories.json)"``.
    """
    p = Path(path)
    if not is_run_dir(p):
        raise InputError(
            f"{p} is not a FlexiClip run folder (missing trajectories.json);"
            " pass the --out folder of `flexiclip animate`"
        )
    return p


def read_keypoints(run_dir: Path) -> np.ndarray:
    """Keypoint trajectories of a run, ``(N, M, 2)`` float64 canvas pixels.

    Parameters
    ----------
    run_dir : Path
        A run folder.

    Raises
    ------
    flexiclip.errors.InputError
        When ``trajectories.json`` is not JSON or has no ``keypoints``.
    ValueError
        When ``keypoints`` is not a numeric ``N×M×2`` array.
    """
    path = run_dir / "trajectories.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{path} is not readable JSON ({exc}); rerun `flexiclip animate`") from exc
    if not isinstance(data, dict) or "keypoints" not in data:
        raise InputError(f"{path} has no 'keypoints' entry; rerun `flexiclip animate`")
    try:
        kp = np.asarray(data["keypoints"], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"trajectories.json keypoints are not an N×M×2 array ({exc})") from exc
    return kp


def read_meshes(run_dir: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-frame vertices ``(N, V, 2)``, faces ``(F, 3)`` and rest ``(V, 2)``.

    Parameters
    ----------
    run_dir : Path
        A run folder.

    Raises
    ------
    ValueError
        When ``meshes.npz`` is missing, unreadable or lacks a key.
    """
    path = run_dir / "meshes.npz"
    if not path.is_file():
        raise ValueError("meshes.npz not found in the run folder")
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in ("vertices", "faces", "rest") if k not in data.files]
            if missing:
                raise ValueError(f"meshes.npz lacks {', '.join(missing)}")
            return data["vertices"], data["faces"], data["rest"]
    except (OSError, EOFError, zipfile.BadZipFile) as exc:
        raise ValueError(f"meshes.npz is not readable ({exc})") from exc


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
    path = run_dir / "mesh.npz"
    if not path.is_file():
        raise ValueError("mesh.npz (with keypoint_ids) not found in the run folder")
    try:
        with np.load(path, allow_pickle=False) as data:
            if "keypoint_ids" not in data.files:
                raise ValueError("mesh.npz lacks keypoint_ids")
            ids = np.asarray(data["keypoint_ids"], dtype=np.int64)
    except (OSError, EOFError, zipfile.BadZipFile) as exc:
        raise ValueError(f"mesh.npz is not readable ({exc})") from exc
    if vertices.ndim != 3 or ids.ndim != 1 or ids.size == 0 or ids.min() < 0 or ids.max() >= vertices.shape[1]:
        raise ValueError("mesh.npz keypoint_ids do not index the vertices of meshes.npz")
    return vertices[:, ids].astype(np.float64)


def read_rgb(path: Path) -> np.ndarray:
    """An image file as ``(H, W, 3)`` uint8 RGB, transparency composited over white.

    Parameters
    ----------
    path : Path
        Any image Pillow reads (PNG with or without alpha, palette, grey).

    Returns
    -------
    np.ndarray
        ``(H, W, 3)`` uint8.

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
    """``frames/frame_<i>.png`` files sorted by their integer index ``i``.

    Parameters
    ----------
    run_dir : Path
        A run folder.

    Returns
    -------
    list of Path
        Empty when there is no ``frames`` folder or no PNG frame.
    """
    folder = run_dir / "frames"
    if not folder.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in folder.iterdir() if (m := _FRAME_NAME.match(p.name))]
    return [p for _, p in sorted(found)]


def read_frames(run_dir: Path) -> np.ndarray:
    """Rendered frames ``(N, H, W, 3)`` uint8 RGB.

    Parameters
    ----------
    run_dir : Path
        A run folder.

    Raises
    ------
    ValueError
        When there are no frames, one is unreadable, or sizes differ.
    """
    paths = frame_paths(run_dir)
    if not paths:
        raise ValueError("no frames/frame_*.png in the run folder")
    frames = [read_rgb(p) for p in paths]
    shapes = {f.shape for f in frames}
    if len(shapes) > 1:
        raise ValueError(f"frames have different sizes {sorted(shapes)}")
    return np.stack(frames)


def find_prompt(config: Any) -> str | None:
    """The ``prompt`` of a loaded config: top level first, then nested sections.

    Parameters
    ----------
    config : Any
        Result of ``yaml.safe_load``.

    Returns
    -------
    str or None
        The first non-empty string found under a ``prompt`` key (breadth first).
    """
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

    Parameters
    ----------
    run_dir : Path
        A run folder.

    Raises
    ------
    ValueError
        When ``config.yaml`` is missing, not YAML, or has no prompt.
    """
    import yaml

    path = run_dir / "config.yaml"
    if not path.is_file():
        raise ValueError("no prompt given and no config.yaml in the run folder")
    try:
        config = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ValueError(f"config.yaml is not readable YAML ({exc})") from exc
    prompt = find_prompt(config)
    if prompt is None:
        raise ValueError("no prompt given and config.yaml has no 'prompt'")
    return prompt
