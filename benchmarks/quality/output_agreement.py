"""Do a run's raster, vector and Lottie outputs show the same picture? (prints JSON)

For each run folder: every PNG frame ``frames/frame_k.png`` against resvg's
render of ``frames/frame_k.svg`` at the same size, and rlottie's frame ``k`` of
``animation.json`` against the PNG frame ``k``: the mean absolute difference over
pixels and RGB channels (0–255), worst frame and per frame. Every image is
composited over white first (RGB or RGBA frames alike), so the comparison holds
whether the PNG frames are opaque or transparent.

Usage::

    python -m benchmarks.quality.output_agreement RUN [RUN ...] [--export] [--threads 1]

``--export`` first rebuilds the run's outputs with ``flexiclip export`` (the current
code) instead of measuring the files already there. Without run folders, runs the
demo into ``runs/output_agreement/demo`` and measures it. Needs ``rlottie-python``
(the ``dev`` extra) for the Lottie figure.
"""

from __future__ import annotations

import argparse
import io
from pathlib import Path

import numpy as np
import torch
from PIL import Image

from benchmarks._lib.report import print_json
from flexiclip.svg.resvg_render import resvg_png


def over_white(im: Image.Image) -> np.ndarray:
    """``(H, W, 3)`` float64 in [0, 255]: the image (any mode) composited over white."""
    a = np.asarray(im.convert("RGBA"), dtype=np.float64)
    alpha = a[..., 3:] / 255.0
    return a[..., :3] * alpha + 255.0 * (1.0 - alpha)


def rlottie_over_white(text: str, frames: int, size: int) -> list[np.ndarray]:
    """rlottie's frames ``0 … frames-1`` of a Lottie document, over white, in [0, 255]."""
    from rlottie_python import LottieAnimation

    anim = LottieAnimation.from_data(text)
    out = []
    for k in range(frames):
        a = np.asarray(anim.render_pillow_frame(frame_num=k, width=size, height=size).convert("RGBA"),
                       dtype=np.float64)
        out.append(a[..., :3] + 255.0 - a[..., 3:])  # rlottie's pixels are premultiplied
    return out


def measure(run: Path) -> dict[str, object]:
    """Per-frame mean |raster − resvg(SVG frame)| and |rlottie − raster| of one run folder."""
    pngs = sorted((run / "frames").glob("frame_*.png"))
    svgs = sorted((run / "frames").glob("frame_*.svg"))
    raster = []
    for p in pngs:
        with Image.open(p) as im:
            raster.append(over_white(im))
    size = raster[0].shape[1]
    vec = []
    for p in svgs:
        png = resvg_png(p.read_text(encoding="utf-8"), p.name, width=size, height=size)
        with Image.open(io.BytesIO(png)) as im:
            vec.append(over_white(im))
    svg_err = [float(np.abs(r - v).mean()) for r, v in zip(raster, vec)]
    result: dict[str, object] = {
        "run": str(run), "frames": len(raster),
        "raster_vs_svg_worst": round(max(svg_err), 3), "raster_vs_svg": [round(e, 2) for e in svg_err],
    }
    lottie = run / "animation.json"
    if lottie.is_file():
        lot = rlottie_over_white(lottie.read_text(encoding="utf-8"), len(raster), size)
        lot_err = [float(np.abs(r - q).mean()) for r, q in zip(raster, lot)]
        result["lottie_vs_raster_worst"] = round(max(lot_err), 3)
        result["lottie_vs_raster"] = [round(e, 2) for e in lot_err]
    return result


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="*", type=Path, help="run folders (default: run the demo)")
    p.add_argument("--export", action="store_true", help="rebuild the outputs with the current code first")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    runs = list(args.runs)
    if not runs:
        from flexiclip.commands.demo import demo_config
        from flexiclip.train.animate import animate

        out = Path("runs/output_agreement/demo")
        animate(demo_config(out), progress=False)
        runs = [out]
    elif args.export:
        from flexiclip.api import export_run

        for run in runs:
            export_run(run)
    print_json({"threads": args.threads, "runs": [measure(r) for r in runs]}, indent=1)


if __name__ == "__main__":
    main()
