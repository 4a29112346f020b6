"""``flexiclip prepare``: rig and mesh a clipart, write rig.json / mesh.npz / mesh.png.

The command around :func:`flexiclip.api.prepare`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from flexiclip.commands.options import add_rig_options

HELP = "rig and mesh a clipart; write rig.json, mesh.npz, mesh.png"
#: What ``run`` imports, loaded first by the console script (:func:`flexiclip.cli.preload_modules`).
PRELOAD = ("flexiclip.api",)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``flexiclip prepare``."""
    p.add_argument("clipart", type=Path, help="SVG, PNG, WebP or JPEG clipart")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--size", type=int, default=256, help="canvas size in pixels (default 256)")
    p.add_argument("--min-angle", type=float, default=20.0, help="minimum triangle angle in degrees")
    p.add_argument("--max-area", type=float, default=None, help="maximum triangle area in px² (default: by size)")
    add_rig_options(p)


def run(args: argparse.Namespace) -> int:
    """Run ``flexiclip prepare``; prints what was built and written."""
    from flexiclip.api import prepare
    from flexiclip.mesh.mesh_config import MeshConfig
    from flexiclip.rig.rig import rig_line

    cfg = MeshConfig(min_angle=args.min_angle) if args.max_area is None else MeshConfig(
        min_angle=args.min_angle, max_area=args.max_area)
    res = prepare(args.clipart, args.out, size=args.size, keypoints=args.keypoints,
                  skeleton=args.skeleton, layers=args.layers, rig=args.rig,
                  auto_rig=args.auto_rig, mesh_config=cfg,
                  max_svg_bytes=int(args.max_svg_mb * 1e6), max_path_commands=args.max_path_commands)
    print(f"{res.clipart.name}: {res.clipart.rig.num_keypoints} keypoints ({res.clipart.rig.source} rig), "
          f"{res.mesh.num_faces} faces, {res.mesh.num_vertices} vertices")
    print(rig_line(res.clipart.rig))
    print("\n".join(res.body.summary_lines()))
    print(f"wrote {res.rig_json}, {res.mesh_npz}, {res.mesh_png}")
    return 0
