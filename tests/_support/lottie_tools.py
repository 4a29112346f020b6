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
