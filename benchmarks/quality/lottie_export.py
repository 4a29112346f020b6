"""Lottie export: file size and rlottie fidelity for a 24-frame clip.

Run ``python -m benchmarks.quality.lottie_export [--frames 24] [--size 256] [--motion wave]
[--threads 1] [CLIPART ...]`` from the repository root; it prints one JSON object::

    {"machine": {...}, "config": {...}, "rows": [{...}, ...]}

Each clipart (default: the bundled Pip plus ``../shared`` cliparts when present) is
moved by a procedural motion (:mod:`benchmarks._lib.procedural_motion`, ARAP-deformed mesh), then for
each coordinate precision (2, 3 and 5 decimals) the row gives the ``animation.json``
size (bytes, and gzipped) and rlottie's mean absolute error (0-255) against

* ``err_vs_vector``: resvg's render of the vector frame (the same geometry exactly, with
  the source document's paint: gradients, clips, masks, filters),
* ``err_vs_frames``: the run's raster frames (mesh renderer, supersample 2, as
  ``animate`` writes them),

at frame 0, the mid-clip frame and the worst frame of the clip; ``write_ms`` is the
time to build and write the file.
"""

from __future__ import annotations

import argparse
import gzip
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks._lib.machine import machine_info
from benchmarks._lib.paths import EXAMPLES, SHARED_CLIPARTS
from benchmarks._lib.procedural_motion import load_rigged, make_motion
from benchmarks._lib.report import print_json
from flexiclip.svg.resvg_render import render_svg_string
from flexiclip.deform.arap import ARAPDeformer
from flexiclip.export.lottie.document import write_lottie
from flexiclip.export.svg.frames import frame_svg_string
from flexiclip.render.mesh_renderer import MeshRenderer
from flexiclip.render.render_config import RenderConfig


def default_cliparts() -> list[Path]:
    paths = [EXAMPLES / "pip.svg"]
    shared = SHARED_CLIPARTS
    for name in ("man_dance", "bat2", "woman_wave"):
        path = shared / name / f"{name}_scaled.svg"
        if path.is_file():
            paths.append(path)
    return paths


def rlottie_rgb(text: str, frames: list[int], size: int) -> np.ndarray:
    from rlottie_python import LottieAnimation

    anim = LottieAnimation.from_data(text)
    out = []
    for k in frames:
        a = np.asarray(anim.render_pillow_frame(frame_num=k, width=size, height=size).convert("RGBA"),
                       dtype=np.float64) / 255.0  # premultiplied
        out.append(a[..., :3] + 1.0 - a[..., 3:])
    return np.stack(out)


def row_for(path: Path, frames: int, size: int, motion: str) -> list[dict[str, Any]]:
    clipart, mesh = load_rigged(path, size)
    poses = make_motion(motion, clipart.rig.keypoints, clipart.rig.edges, frames, size)
    with torch.no_grad():
        verts_t = ARAPDeformer(mesh)(torch.as_tensor(poses, dtype=torch.float32))
        raster = MeshRenderer.from_clipart(clipart, mesh, RenderConfig(size=size, supersample=2))(verts_t).rgb
    raster_rgb = raster.clamp(0, 1).permute(0, 2, 3, 1).numpy().astype(np.float64)
    raster_rgb = np.floor(raster_rgb * 255.0 + 0.5) / 255.0  # as the PNG frames hold it
    vertices = verts_t.double().numpy()
    vector = []
    for k in range(frames):
        rgba = render_svg_string(frame_svg_string(clipart.shapes, mesh, vertices[k], size, source=clipart.source),
                                 size, size)
        vector.append(rgba[..., :3] + 1.0 - rgba[..., 3:])
    vector_rgb = np.stack(vector)
    mid = frames // 2
    rows = []
    for precision in (2, 3, 5):
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            out = write_lottie(clipart.shapes, mesh, vertices, size, 24.0, Path(tmp) / "animation.json",
                               name=clipart.name, precision=precision, source=clipart.source)
            write_ms = 1e3 * (time.perf_counter() - start)
            data = out.read_bytes()
        got = rlottie_rgb(data.decode(), list(range(frames)), size)
        e_vec = np.abs(got - vector_rgb).mean(axis=(1, 2, 3)) * 255
        e_fr = np.abs(got - raster_rgb).mean(axis=(1, 2, 3)) * 255
        rows.append({
            "clipart": path.stem, "shapes": len(clipart.shapes),
            "points": int(sum(len(s.points) for s in clipart.shapes)),
            "frames": frames, "size": size, "motion": motion, "precision": precision,
            "bytes": len(data), "gzip_bytes": len(gzip.compress(data, 9)), "write_ms": round(write_ms, 1),
            "err_vs_vector": {"frame0": round(float(e_vec[0]), 3), "mid": round(float(e_vec[mid]), 3),
                              "worst": round(float(e_vec.max()), 3)},
            "err_vs_frames": {"frame0": round(float(e_fr[0]), 3), "mid": round(float(e_fr[mid]), 3),
                              "worst": round(float(e_fr.max()), 3)},
            "max_motion_px": round(float(np.abs(vertices - vertices[:1]).max()), 2),
        })
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cliparts", nargs="*", type=Path)
    parser.add_argument("--frames", type=int, default=24)
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--motion", default="wave", help="procedural motion: sway, jump or wave")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(max(1, args.threads))
    rows = [r for path in (args.cliparts or default_cliparts()) for r in row_for(path, args.frames, args.size,
                                                                                 args.motion)]
    print_json({
        "machine": machine_info(),
        "config": {"frames": args.frames, "size": args.size, "motion": args.motion, "fps": 24},
        "rows": rows,
    }, indent=1)


if __name__ == "__main__":
    main()
