"""How much of resvg's own test suite the loader keeps intact (prints JSON).

For each ``.svg`` with a reference ``.png`` beside it under
``RESVG/crates/resvg/tests/tests`` (a resvg checkout; no resvg files live in this
repository): the file is loaded as a clipart document
(:func:`~flexiclip.svg.document.parse_svg_document`), and resvg's render of the
sanitised document the loader keeps (``SvgSource.root``: ``<use>`` inlined,
external references removed, ``@media`` decided) is compared with the reference
PNG at the reference's size: the mean |Δ| of straight RGBA over white (×255).

Scope: a file is *out of scope* when the installed resvg, with the options the
project renders with (system fonts skipped, 96 dpi, languages ``en``; external
files resolved beside the test), does not reproduce the reference from the
original file itself within ``--tol``: the loader cannot do better than its
renderer. That is text (no fonts are loaded), features this resvg version draws
differently from the reference's (e.g. the CSS colour-adjust filter functions),
and documents resvg refuses (zero or negative size). Out-of-scope files are
counted and listed (``out_of_scope``), and left out of the shares.

Figures, on all in-scope files and on the held-out third (every third file in
sorted order, starting with the third): files, loaded, refused (and why),
failed (the kept document does not render), crashed (a loader traceback; must
stay 0), and the share of loaded files within ``--tol`` (default 1/255).

Usage::

    python -m benchmarks.quality.resvg_suite /path/to/resvg [--tol 1.0] [--list-misses]
"""

from __future__ import annotations

import argparse
import io
from collections import Counter
from pathlib import Path

import numpy as np
import resvg_py
from PIL import Image

from benchmarks._lib.report import print_json
from flexiclip.errors import FlexiClipError
from flexiclip.svg.conditions import LANGUAGES
from flexiclip.svg.document import parse_svg_document
from flexiclip.svg.resvg_render import resvg_png
from flexiclip.svg.source import to_string

#: resvg options of :func:`flexiclip.svg.resvg_render.resvg_png`, for the original files.
ORIGINAL_OPTIONS: dict[str, object] = {"skip_system_fonts": True, "dpi": 96.0, "languages": list(LANGUAGES)}


def over_white(im: Image.Image) -> np.ndarray:
    a = np.asarray(im.convert("RGBA"), dtype=np.float64)
    return a[..., :3] * (a[..., 3:] / 255.0) + 255.0 * (1.0 - a[..., 3:] / 255.0)


def mean_error(png: bytes, ref: np.ndarray) -> float:
    """Mean |Δ| (0-255) of a PNG over white against ``ref`` (255 when the sizes differ)."""
    with Image.open(io.BytesIO(png)) as im:
        got = over_white(im)
    return float(np.abs(got - ref).mean()) if got.shape == ref.shape else 255.0


def original_error(svg: Path, ref: np.ndarray) -> float:
    """How far resvg's own render of the original file is from the reference (255 if it fails)."""
    try:
        png = bytes(resvg_py.svg_to_bytes(svg_path=str(svg), width=ref.shape[1], height=ref.shape[0],
                                          resources_dir=str(svg.parent), **ORIGINAL_OPTIONS))
    except (ValueError, OSError):
        return 255.0
    return mean_error(png, ref)


def compare(svg: Path, ref: np.ndarray) -> tuple[str, float | None, str]:
    """``(status, error, detail)``: ``loaded`` with the mean |Δ|, ``refused`` or ``failed`` with the message."""
    try:
        doc = parse_svg_document(svg.read_bytes(), 256, svg.name)
    except FlexiClipError as exc:
        return "refused", None, str(exc).split(": ", 1)[-1][:90]
    except Exception as exc:  # noqa: BLE001 - a loader crash is counted (and listed), not fatal to the survey
        return "crashed", None, f"{type(exc).__name__}: {str(exc)[:80]}"
    try:
        png = resvg_png(to_string(doc.source.root), svg.name, width=ref.shape[1], height=ref.shape[0])
    except FlexiClipError as exc:
        return "failed", None, str(exc)[:90]
    return "loaded", mean_error(png, ref), ""


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("resvg", type=Path, help="a resvg checkout (holding crates/resvg/tests/tests)")
    p.add_argument("--tol", type=float, default=1.0, help="mean |Δ| (0-255) counted as a match (default 1)")
    p.add_argument("--list-misses", action="store_true", help="also list the files over --tol and the refusals")
    args = p.parse_args()
    root = args.resvg / "crates" / "resvg" / "tests" / "tests"
    files = sorted(f for f in root.rglob("*.svg") if f.with_suffix(".png").is_file())
    rows, out_of_scope = [], []
    for i, f in enumerate(files):
        with Image.open(f.with_suffix(".png")) as ref_im:
            ref = over_white(ref_im)
        name = f.relative_to(root).as_posix()
        own = original_error(f, ref)
        if own > args.tol:
            out_of_scope.append({"file": name, "held_out": i % 3 == 2, "resvg_error": round(own, 3)})
            continue
        status, err, detail = compare(f, ref)
        rows.append({"file": name, "held_out": i % 3 == 2, "status": status,
                     "error": None if err is None else round(err, 3), "detail": detail})

    def summary(sel: list[dict]) -> dict[str, object]:
        loaded = [r for r in sel if r["status"] == "loaded"]
        ok = [r for r in loaded if r["error"] <= args.tol]
        return {"files": len(sel), "loaded": len(loaded), "refused": sum(r["status"] == "refused" for r in sel),
                "failed": sum(r["status"] == "failed" for r in sel),
                "crashed": sum(r["status"] == "crashed" for r in sel), "within_tol": len(ok),
                "share_within_tol": round(len(ok) / max(1, len(loaded)), 4)}

    doc: dict[str, object] = {"tol": args.tol, "all": summary(rows), "held_out": summary([r for r in rows
                                                                                             if r["held_out"]]),
                              "out_of_scope": {"all": len(out_of_scope),
                                               "held_out": sum(r["held_out"] for r in out_of_scope)},
                              "refusals": Counter(r["detail"] for r in rows if r["status"] == "refused")
                              .most_common(12)}
    if args.list_misses:
        doc["misses"] = [r for r in rows if r["status"] != "loaded" or r["error"] > args.tol]
        doc["out_of_scope_files"] = out_of_scope
    print_json(doc, indent=1)


if __name__ == "__main__":
    main()
