"""What one web request may cost: the web app's limits, checked before any work starts.

The command line trusts its user; a shared server does not. :class:`WebLimits` bounds
the pixels of a raster upload, the keypoints of a rig, the key poses of a keyframes
file, the work of a run (frames × size² × steps), the bytes of one upload request and
the number (and estimated memory) of clipart loads running at once. Every refusal is
an :class:`~flexiclip.errors.InputError`, shown as one ``flexiclip: error:`` line.
"""

from __future__ import annotations

import json
import math
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from flexiclip.errors import InputError

#: Raster formats whose pixel count is read from the header before decoding.
RASTER_EXTENSIONS = (".png", ".webp", ".jpg", ".jpeg")
#: Largest seed (NumPy's and torch's generators both take 32-bit seeds).
MAX_SEED = 2**32 - 1
#: A megabyte, in every message and option of the web app (10⁶ bytes).
MB = 1_000_000


class ServerBusy(InputError):
    """Every load slot is taken: try again (the file itself was not refused)."""


@dataclass(frozen=True)
class WebLimits:
    """Per-request limits of ``flexiclip ui``.

    Attributes
    ----------
    max_pixels : int
        Largest raster clipart, width × height (default 2048², about 0.5 GB to load).
    max_keypoints : int
        Largest rig, in keypoints (uploaded or grown by clicks; AniClipart rigs have 13-20).
    max_key_poses : int
        Most key poses in a keyframes file.
    max_work : int
        Largest frames × size² × steps of one run (default: 4 × the page's defaults).
    max_request_bytes : int
        Largest upload request (all of its files together).
    max_loads : int
        Clipart loads (parse, mesh, previews) running at once.
    load_memory_bytes : int
        Estimated memory the loads running at once may hold together.
    """

    max_pixels: int = 2048 * 2048
    max_keypoints: int = 64
    max_key_poses: int = 64
    max_work: int = 4 * 24 * 256 * 256 * 300
    max_request_bytes: int = 20 * MB
    max_loads: int = 2
    load_memory_bytes: int = 1500 * MB


def whole_number(name: str, value: object, lo: int, hi: int) -> int:
    """``value`` as an int in ``[lo, hi]`` (floats such as 6.0 pass), else :class:`InputError`."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{name} must be a whole number, got {_shown(value)}")
    if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
        raise InputError(f"{name} must be a whole number, got {_shown(value)}")
    v = int(value)
    if not lo <= v <= hi:
        raise InputError(f"{name} must be between {lo} and {hi} here, got {_shown(value)}")
    return v


def number(name: str, value: object, lo: float, hi: float) -> float:
    """``value`` as a finite float in ``[lo, hi]``, else :class:`InputError`."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise InputError(f"{name} must be a number, got {_shown(value)}")
    if not lo <= float(value) <= hi:
        raise InputError(f"{name} must be between {lo:g} and {hi:g} here, got {_shown(value)}")
    return float(value)


def _shown(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 24 else text[:20] + "..."


def check_work(frames: int, size: int, steps: int, limits: WebLimits) -> None:
    """Refuse a run whose frames × size² × steps exceeds ``limits.max_work``."""
    work = int(frames) * int(size) ** 2 * int(steps)
    if work > limits.max_work:
        raise InputError(f"frames × size² × steps is {work:.3g}; this server runs at most {limits.max_work:.3g} "
                         "(fewer frames, a smaller size or fewer steps)")


def raster_pixels(path: Path) -> int:
    """Width × height of a raster file, read from its header (nothing is decoded)."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            w, h = im.size
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise InputError(f"{Path(path).name}: not a readable image ({' '.join(str(exc).split())[:80]})") from None
    except Image.DecompressionBombError:
        raise InputError(f"{Path(path).name}: image too large") from None
    return int(w) * int(h)


def check_clipart_file(path: Path, limits: WebLimits) -> None:
    """Refuse a raster clipart over ``limits.max_pixels`` (SVGs are rasterised at the canvas size)."""
    path = Path(path)
    if path.suffix.lower() in RASTER_EXTENSIONS:
        px = raster_pixels(path)
        if px > limits.max_pixels:
            side = int(math.isqrt(limits.max_pixels))
            raise InputError(f"{path.name} has {px:,} pixels; this server takes images up to {limits.max_pixels:,} "
                             f"({side} × {side}): scale it down first")


def _json(path: Path) -> object:
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{Path(path).name}: not JSON ({exc})") from None


def _check_list_length(path: Path, key: str, limit: int, what: str, takes: str) -> None:
    """Refuse a JSON file whose ``key`` list is longer than ``limit`` (before it is read further)."""
    data = _json(path)
    items = data.get(key) if isinstance(data, dict) else None
    if isinstance(items, list) and len(items) > limit:
        raise InputError(f"{Path(path).name} has {len(items)} {what}; this server takes {takes} {limit}")


def check_rig_file(path: Path, limits: WebLimits) -> None:
    """Refuse a rig.json with more than ``limits.max_keypoints`` keypoints (before it is meshed)."""
    _check_list_length(path, "keypoints", limits.max_keypoints, "keypoints", "rigs of up to")


def check_keypoint_count(count: int, limits: WebLimits) -> None:
    """Refuse a rig (from any source) of more than ``limits.max_keypoints`` keypoints."""
    if count > limits.max_keypoints:
        raise InputError(f"the rig has {count} keypoints; this server takes rigs of up to {limits.max_keypoints}")


def check_keyframes_file(path: Path, limits: WebLimits) -> None:
    """Refuse a keyframes file with more than ``limits.max_key_poses`` key poses (before it is read)."""
    _check_list_length(path, "keyframes", limits.max_key_poses, "key poses", "up to")


def load_estimate(path: Path) -> int:
    """Estimated peak bytes of loading clipart ``path`` (parse, mesh, previews).

    Measured on this project's loads: about 350 MB of interpreter and libraries (counted
    once, not here), 64 MB per load, and 25 bytes per raster pixel (40 counted) or, for
    an SVG, about 30 times its size in bytes.
    """
    path = Path(path)
    if path.suffix.lower() in RASTER_EXTENSIONS:
        return 64 * MB + 40 * raster_pixels(path)
    return 64 * MB + 30 * path.stat().st_size


class LoadGate:
    """At most ``limits.max_loads`` loads at once, holding at most ``limits.load_memory_bytes`` together."""

    def __init__(self, limits: WebLimits) -> None:
        self.limits = limits
        self._lock = threading.Lock()
        self._running = 0
        self._reserved = 0

    @contextmanager
    def admit(self, estimate: int) -> Iterator[None]:
        """Hold a load slot and ``estimate`` bytes for the ``with`` body, else :class:`InputError` at once."""
        lim = self.limits
        if estimate > lim.load_memory_bytes:
            raise InputError(f"loading this file would take about {estimate / MB:.0f} MB; this server allows "
                             f"{lim.load_memory_bytes / MB:.0f} MB")
        with self._lock:
            if self._running >= lim.max_loads or self._reserved + estimate > lim.load_memory_bytes:
                raise ServerBusy("the server is busy loading other cliparts; try again in a few seconds")
            self._running += 1
            self._reserved += estimate
        try:
            yield
        finally:
            with self._lock:
                self._running -= 1
                self._reserved -= estimate
