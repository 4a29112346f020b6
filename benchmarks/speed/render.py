"""Speed of the differentiable renderer and of the exports.

Run ``python -m benchmarks.speed.render [--clipart FILE] [--frames 24] [--threads T]``
from the repository root; it prints one JSON object::

    {"machine": {...}, "config": {...}, "render": [{...}, ...], "export": {...}}

``render`` rows: a mesh of about 500 and about 2000 faces, supersample 1 and 2,
``frames`` frames of a smoothly deformed clipart at 256 px; times are medians (ms)
over repeats after warm-up, plus the first call (which pays one-off allocation
costs). ``export``: writing PNG frames, GIF, MP4, per-frame SVG, animated SVG, and
resvg rasterisation of the vector frames at 4× (ms, one run each, into a
temporary folder that is deleted afterwards).

The clipart defaults to ``../shared/cliparts/man_dance`` when present, else the
bundled example.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Any
from collections.abc import Callable

import numpy as np
import torch

from benchmarks._lib.machine import machine_info
from benchmarks._lib.paths import EXAMPLES, SHARED_CLIPARTS
from benchmarks._lib.report import print_json
from benchmarks._lib.timing import first_and_median_ms
from flexiclip.clipart.load import load
from flexiclip.export.svg.animated import write_animated_svg
from flexiclip.export.raster import rasterize_svg_frames, write_gif, write_mp4, write_png_frames
from flexiclip.export.svg.frames import write_svg_frames
from flexiclip.mesh.build_mesh import MeshConfig, build_mesh
from flexiclip.mesh.mesh import Mesh
from flexiclip.render.mesh_renderer import MeshRenderer
from flexiclip.render.render_config import RenderConfig

Row = dict[str, Any]


def default_clipart() -> Path:
    shared = SHARED_CLIPARTS / "man_dance" / "man_dance_scaled.svg"
    return shared if shared.is_file() else EXAMPLES / "pip.svg"


def mesh_with_faces(clipart: Any, target: int) -> Mesh:
    """The clipart's mesh with about ``target`` faces (area bound scaled from the default)."""
    cfg = MeshConfig()
    area = cfg.area_bound(clipart.size)
    mesh = build_mesh(clipart, cfg)
    for _ in range(3):
        if abs(mesh.num_faces - target) < 0.1 * target:
            break
        area *= mesh.num_faces / target
        mesh = build_mesh(clipart, MeshConfig(max_area=area))
    return mesh


def wobble(mesh: Mesh, frames: int, amplitude: float = 3.0) -> np.ndarray:
    """``(frames, V, 2)`` smooth, non-rigid deformation of the rest mesh."""
    v = mesh.vertices
    t = np.linspace(0.0, 2 * np.pi, frames, endpoint=False)[:, None]
    dx = amplitude * np.sin(t + v[None, :, 1] / 40.0)
    dy = amplitude * np.cos(1.3 * t + v[None, :, 0] / 35.0)
    return v[None] + np.stack([dx, dy], -1)


def render_rows(clipart: Any, frames: int, repeats: int, device: str) -> list[Row]:
    rows = []
    for target in (500, 2000):
        mesh = mesh_with_faces(clipart, target)
        verts = torch.from_numpy(wobble(mesh, frames)).float().to(device)
        for ss in (1, 2):
            r = MeshRenderer.from_clipart(clipart, mesh, RenderConfig(size=256, supersample=ss)).to(device)

            def forward(r: MeshRenderer = r, verts: torch.Tensor = verts) -> None:
                with torch.no_grad():
                    r(verts)

            def forward_backward(r: MeshRenderer = r, verts: torch.Tensor = verts) -> None:
                x = verts.clone().requires_grad_()
                r(x).rgb.square().mean().backward()

            f_first, f_med = first_and_median_ms(forward, repeats, 1)
            fb_first, fb_med = first_and_median_ms(forward_backward, repeats, 1)
            rows.append({
                "faces": mesh.num_faces, "active_faces": r.num_active_faces, "vertices": mesh.num_vertices,
                "supersample": ss, "frames": frames, "size": 256,
                "forward_ms": f_med, "forward_backward_ms": fb_med,
                "first_forward_ms": f_first, "first_forward_backward_ms": fb_first,
            })
    return rows


def export_times(clipart: Any, frames: int, device: str) -> Row:
    mesh = build_mesh(clipart)
    v = wobble(mesh, frames)
    r = MeshRenderer.from_clipart(clipart, mesh, RenderConfig()).to(device)
    with torch.no_grad():
        rgb = r(torch.from_numpy(v).float().to(device)).rgb
    u8 = (rgb.clamp(0, 1).permute(0, 2, 3, 1).cpu().numpy() * 255 + 0.5).astype(np.uint8)
    out: Row = {"frames": frames, "faces": mesh.num_faces, "shapes": len(clipart.shapes)}
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)

        def timed(name: str, fn: Callable[[], Any]) -> Any:
            start = time.perf_counter()
            result = fn()
            out[f"{name}_ms"] = round(1e3 * (time.perf_counter() - start), 1)
            return result

        timed("png_frames", lambda: write_png_frames(u8, d / "frames"))
        timed("gif", lambda: write_gif(u8, d / "animation.gif", 24))
        timed("mp4", lambda: write_mp4(u8, d / "animation.mp4", 24))
        svgs = timed("svg_frames", lambda: write_svg_frames(clipart.shapes, mesh, v, clipart.size, d / "frames",
                                                            source=clipart.source))
        path = timed("animated_svg", lambda: write_animated_svg(clipart.shapes, mesh, v, clipart.size, 24,
                                                                  d / "animation.svg", source=clipart.source))
        out["animated_svg_bytes"] = path.stat().st_size
        hq = timed("resvg_4x", lambda: rasterize_svg_frames(svgs, scale=4))
        out["resvg_4x_shape"] = list(hq.shape)
        timed("mp4_4x", lambda: write_mp4(hq, d / "animation_hq.mp4", 24))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clipart", type=Path, default=default_clipart())
    parser.add_argument("--frames", type=int, default=24)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=0, help="torch CPU threads (0: torch's default)")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--skip-export", action="store_true")
    args = parser.parse_args()
    if args.threads > 0:
        torch.set_num_threads(args.threads)
    clipart = load(args.clipart, size=256, supersample=4)
    result = {
        "machine": machine_info(device=args.device),
        "config": {"clipart": args.clipart.name, "frames": args.frames, "repeats": args.repeats},
        "render": render_rows(clipart, args.frames, args.repeats, args.device),
        "export": None if args.skip_export else export_times(clipart, args.frames, args.device),
    }
    print_json(result, indent=1)


if __name__ == "__main__":
    main()
