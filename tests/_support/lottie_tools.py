"""Test helpers for the Lottie export: the project-local npm tools and rlottie rendering."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tests._support.cliparts import REPO

NODE_DIR = REPO / ".ci" / "node"  # package.json pins the versions; `make test` installs them here
SPECS = NODE_DIR / "node_modules" / "@lottie-animation-community" / "lottie-specs"
SCHEMA = SPECS / "src" / "data" / "lottie.schema.json"
LOTTIE_WEB = NODE_DIR / "node_modules" / "lottie-web" / "build" / "player" / "lottie.min.js"


def node_file(path: Path) -> Path:
    """A file of the project-local npm packages, installing them first if needed.

    Runs `npm ci` (the versions pinned in .ci/node/package-lock.json) when they are absent;
    skips (with the reason) only when npm is missing; a failing install fails the test.
    """
    if not path.is_file():
        npm = shutil.which("npm")
        if npm is None:
            pytest.skip("npm not found: cannot install the Lottie schema / lottie-web into .ci/node")
        subprocess.run([npm, "ci", "--prefix", str(NODE_DIR), "--no-audit", "--no-fund", "--loglevel=error"],
                       check=True, timeout=300, stdout=subprocess.DEVNULL)
    assert path.is_file(), f"npm install did not provide {path}"
    return path


def lottie_schema_validator():
    """A ``jsonschema`` validator for the Lottie specification's schema (draft 2020-12)."""
    import jsonschema

    schema = json.loads(node_file(SCHEMA).read_text(encoding="utf-8"))
    return jsonschema.Draft202012Validator(schema)


def schema_errors(doc: dict) -> list[str]:
    """Every schema violation of ``doc`` as ``path: message`` lines (empty = valid)."""
    return [f"{'/'.join(map(str, e.absolute_path))}: {e.message[:200]}"
            for e in lottie_schema_validator().iter_errors(doc)]


def rlottie_frames(text: str, frames: list[int], size: int) -> np.ndarray:
    """rlottie's pictures ``(len(frames), size, size, 3)`` in [0, 1], composited over white."""
    from rlottie_python import LottieAnimation

    anim = LottieAnimation.from_data(text)
    out = []
    for k in frames:
        im = anim.render_pillow_frame(frame_num=k, width=size, height=size)
        a = np.asarray(im.convert("RGBA"), dtype=np.float64) / 255.0  # rlottie's pixels are premultiplied
        out.append(a[..., :3] + 1.0 - a[..., 3:])
    return np.stack(out)


#: A pixel is off when one of its channels differs by more than this (in [0, 1]).
OFF_BY = 10.0 / 255.0
#: Side (px) of the square regions in which :func:`off_pixels` counts.
REGION = 32


def off_pixels(got: np.ndarray, want: np.ndarray, region: int = REGION) -> np.ndarray:
    """Pixels off by more than :data:`OFF_BY` in each ``region``-px square of two ``(H, W, 3)`` pictures.

    A mean over the whole picture hides a local error (a radial highlight in the wrong
    place moves ~900 pixels by more than 10/255 yet shifts a 128 px mean by under 1/255);
    a count per region does not. Returns ``(ceil(H / region), ceil(W / region))`` ints.
    """
    assert got.shape == want.shape, (got.shape, want.shape)
    off = (np.abs(np.asarray(got, np.float64) - np.asarray(want, np.float64)) > OFF_BY).any(axis=-1)
    h, w = off.shape
    rows, cols = -(-h // region), -(-w // region)
    padded = np.zeros((rows * region, cols * region), dtype=np.int64)
    padded[:h, :w] = off
    return padded.reshape(rows, region, cols, region).sum(axis=(1, 3))


def assert_pictures_match(got: np.ndarray, want: np.ndarray, mean: float, most_off: int, what: object = "") -> None:
    """The mean error (in /255) is under ``mean`` and no region has more than ``most_off`` pixels off."""
    err = float(np.abs(np.asarray(got, np.float64) - np.asarray(want, np.float64)).mean() * 255.0)
    counts = off_pixels(got, want)
    assert err < mean, (what, "mean error /255", err)
    assert counts.max() <= most_off, (what, f"pixels off by > 10/255 per {REGION} px region", counts.tolist())
