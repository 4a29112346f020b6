"""All metrics of a finished run folder, and ``metrics.json``.

Reads the run folder written by ``flexiclip animate`` (see docs/contracts.md,
"Run folder"):

* ``trajectories.json`` — ``{"fps", "size", "keypoints": N×M×2}``; its presence
  is what makes a folder a run folder.
* ``meshes.npz`` — ``vertices`` (N×V×2), ``faces`` (F×3), ``rest`` (V×2). Gives GD
  and VJ, and with ``mesh.npz``'s ``keypoint_ids`` the final mesh's keypoint
  vertices, from which DS, AE and MV are computed (so they see the temporal
  correction; without those files they fall back to ``trajectories.json``).
* ``frames/frame_*.png`` — rendered frames in index order. Give TC, CLIP, X-CLIP.
  Transparent pixels are composited over white.
* ``rest.png`` (optional) — the input clipart rendered on the canvas; it is the
  CLIP identity reference when present, otherwise frame 0 is (frame 0 is the
  rest pose, ``p_0`` = the clipart's own keypoints).
* ``config.yaml`` — the prompt for X-CLIP (key ``prompt``, or the first
  ``prompt`` string in a nested section) unless one is passed in.

A metric that cannot be computed (file missing, malformed content, model not
given) is ``None`` and its reason is in ``result["skipped"]``.
"""

from __future__ import annotations

import json
import logging
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from flexiclip.metrics.animation_energy import animation_energy
from flexiclip.metrics.deformation_smoothness import deformation_smoothness
from flexiclip.metrics.geometric_deviation import geometric_deviation
from flexiclip.metrics.motion_vibrancy import motion_vibrancy
from flexiclip.metrics.vertex_jitter import vertex_jitter
from flexiclip.metrics.temporal_consistency import temporal_consistency
from flexiclip.runs.layout import METRICS, REST, require_run_dir
from flexiclip.runs.read import (
    frame_paths,
    read_final_keypoints,
    read_frames,
    read_keypoints,
    read_meshes,
    read_prompt,
    read_rgb,
)

if TYPE_CHECKING:
    from flexiclip.metrics.clip_identity import ClipIdentity
    from flexiclip.metrics.xclip_alignment import XClipAlignment

logger = logging.getLogger(__name__)

METRIC_KEYS = ("MV", "TC", "GD", "DS", "AE", "VJ", "CLIP", "XCLIP")
"""Metric names, in the order they are reported."""

UNITS = {
    "MV": "px",
    "TC": "intensity (0-255)",
    "GD": "%",
    "DS": "px/frame",
    "AE": "px^2",
    "VJ": "px/frame^2",
    "CLIP": "cosine",
    "XCLIP": "cosine",
}
"""Unit of each metric."""

BETTER = {
    "MV": "higher",
    "TC": "lower",
    "GD": "lower",
    "DS": "lower",
    "AE": "higher",
    "VJ": "lower",
    "CLIP": "higher",
    "XCLIP": "higher",
}
"""Which direction of each metric is better."""

def _finite(value: float) -> float:
    """``float(value)``, raising ``ValueError`` for NaN/inf (not JSON numbers)."""
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"result is not finite ({value})")
    return value


def compute_run_metrics(
    run_dir: str | os.PathLike[str],
    clip: ClipIdentity | None = None,
    xclip: XClipAlignment | None = None,
    prompt: str | None = None,
) -> dict[str, Any]:
    """Compute MV, TC, GD, DS, AE, VJ, CLIP identity and X-CLIP alignment of a run.

    Parameters
    ----------
    run_dir : str or PathLike
        A run folder (see the module docstring).
    clip : ClipIdentity, optional
        CLIP identity scorer; CLIP is skipped without one.
    xclip : XClipAlignment, optional
        X-CLIP scorer; XCLIP is skipped without one.
    prompt : str, optional
        Text for X-CLIP; read from ``config.yaml`` when not given.

    Returns
    -------
    dict
        ``{"MV", "TC", "GD", "DS", "AE", "VJ", "CLIP", "XCLIP"}`` → float or None,
        ``"skipped"``: {metric: reason} for each None, ``"units"``: {metric:
        unit}, ``"better"``: {metric: "higher" | "lower"}, ``"inputs"``:
        {"frames": count, "reference": file name or None, "prompt": str or None,
        "keypoints": "meshes.npz" or "trajectories.json" (the source of DS/AE/MV)}.

    Raises
    ------
    flexiclip.errors.InputError
        When ``run_dir`` is not a run folder or ``trajectories.json`` is broken.
    """
    run = require_run_dir(run_dir)
    values: dict[str, float | None] = dict.fromkeys(METRIC_KEYS)
    skipped: dict[str, str] = {}

    def attempt(name: str, compute: Callable[[], float]) -> None:
        try:
            values[name] = _finite(compute())
        except ValueError as exc:
            values[name] = None
            skipped[name] = str(exc)

    keypoints = read_keypoints(run)  # validates trajectories.json
    keypoint_source = "trajectories.json"
    try:
        keypoints = read_final_keypoints(run)
        keypoint_source = "meshes.npz"
    except ValueError as exc:
        logger.info("DS/AE/MV from trajectories.json: %s", exc)
    attempt("DS", lambda: deformation_smoothness(keypoints))
    attempt("AE", lambda: animation_energy(keypoints))
    attempt("MV", lambda: motion_vibrancy(keypoints))
    def gd() -> float:
        vertices, faces, rest = read_meshes(run)
        return geometric_deviation(vertices, rest, faces)

    attempt("GD", gd)
    attempt("VJ", lambda: vertex_jitter(read_meshes(run)[0]))

    frames: np.ndarray | None = None
    try:
        frames = read_frames(run)
    except ValueError as exc:
        for name in ("TC", "CLIP", "XCLIP"):
            skipped[name] = str(exc)

    reference_name: str | None = None
    used_prompt: str | None = None
    if frames is not None:
        attempt("TC", lambda: temporal_consistency(frames))
        if clip is None:
            skipped["CLIP"] = "no CLIP model given (e.g. openai/clip-vit-base-patch32)"
        else:
            rest = run / REST
            reference_name = rest.name if rest.is_file() else frame_paths(run)[0].name
            reference = read_rgb(rest) if rest.is_file() else frames[0]
            attempt("CLIP", lambda: clip(frames, reference))
        if xclip is None:
            skipped["XCLIP"] = "no X-CLIP model given (e.g. microsoft/xclip-base-patch32)"
        else:
            try:
                used_prompt = prompt if prompt is not None else read_prompt(run)
            except ValueError as exc:
                skipped["XCLIP"] = str(exc)
            else:
                text = used_prompt
                attempt("XCLIP", lambda: xclip(frames, text))

    for name, reason in skipped.items():
        logger.info("metric %s skipped: %s", name, reason)
    return {
        **values,
        "skipped": {k: skipped[k] for k in METRIC_KEYS if k in skipped},
        "units": dict(UNITS),
        "better": dict(BETTER),
        "inputs": {
            "frames": 0 if frames is None else int(frames.shape[0]),
            "reference": reference_name,
            "prompt": used_prompt,
            "keypoints": keypoint_source,
        },
    }


def write_metrics_json(run_dir: str | os.PathLike[str], metrics: dict[str, Any]) -> Path:
    """Write ``metrics`` to ``<run_dir>/metrics.json`` (indented, strict JSON).

    Parameters
    ----------
    run_dir : str or PathLike
        The run folder; nothing is written anywhere else.
    metrics : dict
        Result of :func:`compute_run_metrics` (NaN/inf are refused).

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    flexiclip.errors.InputError
        When ``run_dir`` is not a run folder.
    """
    run = require_run_dir(run_dir)
    path = run / METRICS
    text = json.dumps(metrics, indent=2, allow_nan=False) + "\n"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path
