"""Telegram stickers: an animated ``.tgs`` (gzipped Lottie) and a WebM (VP9) video sticker.

Telegram's limits (core.telegram.org/stickers, checked 2025): animated stickers are
512 × 512 px, 30 or 60 fps, at most 3 s, looped, at most 64 KB gzipped, and use no
expressions, masks, effects, images, texts, 3D layers, merge paths, stars, gradient
strokes, repeaters or time remapping; video stickers are VP9 WebM without audio, 512 px
on their longer side, at most 30 fps, 3 s and 256 KB.

:func:`tgs_document` turns the run's ``animation.json`` into a sticker: its layers go
into one precomposition scaled to 512 px, the clip is retimed to :data:`TGS_FPS` (played
faster when it lasts over 3 s), and numbers are rounded to fewer decimals, then every
other keyframe dropped, until the gzipped file fits (:func:`write_tgs` reports what that
cost). The ``lottie`` package's ``TgsValidator`` checks the result when it is installed.
"""

from __future__ import annotations

import copy
import functools
import gzip
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from flexiclip.errors import InputError
from flexiclip.export.background import to_rgba_frames
from flexiclip.export.webm import write_webm
from flexiclip.io_utils import atomic_write

__all__ = ["TGS_SIZE", "TGS_FPS", "TGS_MAX_BYTES", "TgsReport", "tgs_document", "write_tgs", "validate_tgs",
           "write_video_sticker"]

TGS_SIZE = 512
TGS_FPS = 30
TGS_MAX_SECONDS = 3.0
TGS_MAX_BYTES = 64 * 1024
VIDEO_MAX_BYTES = 256 * 1024
VIDEO_MAX_FPS = 30


@dataclass(frozen=True)
class TgsReport:
    """What :func:`write_tgs` wrote and what fitting it into 64 KB cost.

    Attributes
    ----------
    bytes : int
        Size of the ``.tgs`` file.
    decimals : int
        Decimals kept in every number.
    keyframe_step : int
        1: every keyframe kept; ``k``: every ``k``-th (and the last) of each property.
    rounding_px : float
        Largest displacement rounding alone can cause, in sticker pixels.
    seconds : float
        Duration of one loop.
    problems : list of str
        The validator's findings (empty: valid, or no validator installed).
    """

    bytes: int
    decimals: int
    keyframe_step: int
    rounding_px: float
    seconds: float
    problems: list[str]


def _retime(node: Any, factor: float) -> None:
    """Multiply every time of a Lottie tree (keyframe ``t``, layer ``ip``/``op``/``st``) by ``factor``."""
    if isinstance(node, list):
        for item in node:
            _retime(item, factor)
        return
    if not isinstance(node, dict):
        return
    if "ty" in node:  # a layer (shape items have no ip/op/st)
        for key in ("ip", "op", "st"):
            if isinstance(node.get(key), (int, float)):
                node[key] = node[key] * factor
    if "s" in node and isinstance(node.get("t"), (int, float)) and "ty" not in node:  # a keyframe
        node["t"] = node["t"] * factor
    for value in node.values():
        _retime(value, factor)


def _decimate(node: Any, step: int) -> None:
    """Keep every ``step``-th keyframe (and the last) of each animated property."""
    if isinstance(node, list):
        for item in node:
            _decimate(item, step)
        return
    if not isinstance(node, dict):
        return
    k = node.get("k")
    if node.get("a") == 1 and isinstance(k, list) and len(k) > 2 and all(isinstance(f, dict) for f in k):
        node["k"] = [f for i, f in enumerate(k) if i % step == 0 or i == len(k) - 1]
    for value in node.values():
        _decimate(value, step)


def _rounded(node: Any, decimals: int) -> Any:
    if isinstance(node, float):
        r = round(node, decimals)
        return int(r) if decimals == 0 or r == int(r) else r
    if isinstance(node, list):
        return [_rounded(v, decimals) for v in node]
    if isinstance(node, dict):
        return {k: _rounded(v, decimals) for k, v in node.items()}
    return node


def tgs_document(doc: dict, decimals: int = 3, keyframe_step: int = 1) -> dict:
    """A Telegram sticker document from a Lottie document (not changed).

    Parameters
    ----------
    doc : dict
        A Lottie animation (``w``, ``h``, ``fr``, ``ip``, ``op``, ``layers``).
    decimals : int
        Decimals kept in every number.
    keyframe_step : int
        Keep every ``keyframe_step``-th keyframe of each property (1: all).

    Returns
    -------
    dict
        512 × 512 px, :data:`TGS_FPS` fps, at most 3 s, the drawing in one scaled precomposition.
    """
    src = copy.deepcopy(doc)
    frames = float(src["op"]) - float(src.get("ip", 0))
    seconds = min(frames / float(src["fr"]), TGS_MAX_SECONDS)
    factor = TGS_FPS * seconds / frames
    _retime(src["layers"], factor)
    for asset in src.get("assets", []):
        _retime(asset.get("layers", []), factor)
    if keyframe_step > 1:
        _decimate(src["layers"], keyframe_step)
    op = int(math.ceil(frames * factor - 1e-9))
    w, h = float(src["w"]), float(src["h"])
    scale = 100.0 * TGS_SIZE / max(w, h)
    const = lambda v: {"a": 0, "k": v}  # noqa: E731
    main = {"id": "flexiclip_drawing", "layers": src["layers"]}
    layer = {"ddd": 0, "ind": 1, "ty": 0, "nm": src.get("nm", "drawing"), "refId": main["id"], "sr": 1,
             "ks": {"o": const(100), "r": const(0), "p": const([TGS_SIZE / 2, TGS_SIZE / 2, 0]),
                    "a": const([w / 2, h / 2, 0]), "s": const([scale, scale, 100])},
             "ao": 0, "w": w, "h": h, "ip": 0, "op": op, "st": 0, "bm": 0}
    out = {"tgs": 1, "v": src.get("v", "5.7.0"), "fr": TGS_FPS, "ip": 0, "op": op, "w": TGS_SIZE,
           "h": TGS_SIZE, "nm": src.get("nm", "sticker"), "ddd": 0,
           "assets": [*src.get("assets", []), main], "layers": [layer]}
    return dict(_rounded(out, decimals))


def validate_tgs(data: bytes) -> list[str]:
    """The ``lottie`` package's Telegram validator findings (warnings and errors) for a ``.tgs``;
    empty when valid, or when the package is not installed (``pip install lottie``)."""
    try:
        from lottie.exporters.tgs_validator import Severity, TgsValidator
        from lottie.objects import Animation
    except ImportError:
        return []
    validator = TgsValidator(Severity.Warning)
    validator.check_size(len(data))
    validator(Animation.load(json.loads(gzip.decompress(data))))
    return [str(e) for e in validator.errors]


def _write_bytes(path: Path, body: bytes) -> None:
    path.write_bytes(body)


def write_tgs(doc: dict, path: Path) -> TgsReport:
    """Write the smallest-change sticker of ``doc`` that fits in 64 KB to ``path`` (``.tgs``).

    Tries 3, 2, 1 and 0 decimals, then drops every other keyframe (steps 2, 3, 4), and
    writes the first that fits.

    Raises
    ------
    InputError
        When even the coarsest version is over 64 KB (a drawing with very many shapes).
    """
    scale = TGS_SIZE / max(float(doc["w"]), float(doc["h"]))
    for step in (1, 2, 3, 4):
        for decimals in (3, 2, 1, 0):
            sticker = tgs_document(doc, decimals, step)
            data = gzip.compress(json.dumps(sticker, separators=(",", ":")).encode("utf-8"), 9, mtime=0)
            if len(data) <= TGS_MAX_BYTES:
                atomic_write(Path(path), functools.partial(_write_bytes, body=data))
                return TgsReport(len(data), decimals, step, 0.5 * 10.0 ** -decimals * scale,
                                 sticker["op"] / TGS_FPS, validate_tgs(data))
    raise InputError(f"the sticker is {len(data) // 1024} KB even with every 4th keyframe and whole numbers; "
                     "Telegram allows 64 KB (try a simpler drawing or fewer --frames)")


def write_video_sticker(frames: np.ndarray, path: Path, fps: float) -> Path:
    """A Telegram video sticker: VP9 WebM with alpha, 512 px on its longer side, ≤ 30 fps, ≤ 3 s, ≤ 256 KB.

    A clip over 3 s plays faster (up to 30 fps), then drops frames evenly; the quality
    (CRF) is lowered step by step until the file fits.

    Raises
    ------
    InputError
        When even the lowest quality is over 256 KB.
    """
    f = to_rgba_frames(frames)
    n, h, w = f.shape[:3]
    rate = float(min(max(fps, n / TGS_MAX_SECONDS), VIDEO_MAX_FPS))
    keep = np.arange(n) if n / rate <= TGS_MAX_SECONDS + 1e-9 else np.unique(
        np.floor(np.arange(int(TGS_MAX_SECONDS * rate)) * n / int(TGS_MAX_SECONDS * rate)).astype(int))
    side = (TGS_SIZE, max(1, round(TGS_SIZE * h / w))) if w >= h else (max(1, round(TGS_SIZE * w / h)), TGS_SIZE)
    # resized premultiplied ("RGBa"), so transparent pixels do not bleed dark into the edges
    big = np.stack([np.asarray(Image.fromarray(f[i], "RGBA").convert("RGBa").resize(side, Image.Resampling.LANCZOS)
                               .convert("RGBA")) for i in keep])
    for crf in (30, 36, 42, 48, 56, 63):
        write_webm(big, Path(path), rate, crf=crf)
        if Path(path).stat().st_size <= VIDEO_MAX_BYTES:
            return Path(path)
    raise InputError(f"the video sticker is {Path(path).stat().st_size // 1024} KB at the lowest quality; "
                     "Telegram allows 256 KB")
