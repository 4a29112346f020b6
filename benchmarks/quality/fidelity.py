"""Paint fidelity of SVG cliparts: texture and vector frame 0 against resvg's render of the original.

Run ``python -m benchmarks.quality.fidelity [PATH ...] [--size 256] [--supersample 4] [--no-vector]``
from the repository root. ``PATH`` is an SVG file or a folder (searched
recursively for ``*.svg``, rig keypoint files ``*_keypoint*.svg`` left out); the
default is every SVG of the repository (``src/flexiclip/examples``, ``tests/data/paint``)
and ``../shared/cliparts`` when present. It prints one JSON object::

    {"machine": {...}, "config": {...}, "files": [{...}, ...], "summary": {...}}

Each file row (:func:`flexiclip.metrics.svg_fidelity.svg_fidelity`) holds
``texture`` (the clipart's texture, layers composited), ``flat_texture`` (the
flattened shapes alone: the first release's texture) and ``vector_frame0``
(``frames/frame_000.svg`` at the rest pose rendered by resvg), each the mean
absolute difference of premultiplied RGBA × 255 at ``size * supersample`` px;
a file that cannot be loaded gets ``error``. ``summary`` gives the median and
maximum of each figure and the files over 1.0/255.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from benchmarks._lib.machine import machine_info
from benchmarks._lib.paths import EXAMPLES, REPO, SHARED_CLIPARTS
from benchmarks._lib.report import print_json
from flexiclip.errors import FlexiClipError
from flexiclip.metrics.svg_fidelity import svg_fidelity

LIMIT = 1.0


def svg_files(paths: list[Path]) -> list[Path]:
    """SVG files under ``paths`` (files as given, folders recursively), rig keypoint files left out."""
    out: list[Path] = []
    for p in paths:
        found = sorted(p.glob("**/*.svg")) if p.is_dir() else [p]
        out += [f for f in found if "_keypoint" not in f.name]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paths", nargs="*", type=Path)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--supersample", type=int, default=4)
    ap.add_argument("--no-vector", action="store_true", help="skip the mesh and the vector frame")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(args.threads)
    paths = args.paths or [EXAMPLES, REPO / "tests" / "data" / "paint"]
    if not args.paths and SHARED_CLIPARTS.is_dir():
        paths.append(SHARED_CLIPARTS)
    rows = []
    for f in svg_files(paths):
        t0 = time.perf_counter()
        try:
            row = svg_fidelity(f, args.size, args.supersample, vector=not args.no_vector)
        except (FlexiClipError, ValueError) as exc:
            row = {"file": str(f), "error": str(exc).splitlines()[0]}
        row["seconds"] = round(time.perf_counter() - t0, 2)
        rows.append(row)
    summary = {}
    for key in ("texture", "flat_texture", "vector_frame0"):
        vals = [r[key] for r in rows if key in r]
        if vals:
            summary[key] = {"median": statistics.median(vals), "max": max(vals),
                            "over_1": [Path(r["file"]).name for r in rows if r.get(key, 0) > LIMIT]}
    summary["errors"] = [Path(r["file"]).name for r in rows if "error" in r]
    print_json({
        "machine": machine_info(threads=args.threads),
        "config": {"size": args.size, "supersample": args.supersample, "vector": not args.no_vector},
        "files": rows,
        "summary": summary,
    }, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
