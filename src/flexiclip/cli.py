"""The ``flexiclip`` command line: ``prepare``, ``animate``, ``motions``, ``metrics``, ``export``, ``demo``, ``batch``.

User mistakes end with one line on stderr (``flexiclip: error: ...``) and exit
status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

from flexiclip import __version__
from flexiclip.errors import FlexiClipError


def _add_rig_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--keypoints", type=Path, help="keypoint file: AniClipart keypoint SVG or rig.json")
    p.add_argument("--skeleton", type=Path, help="AniClipart skeleton file (`i j` per line, 0-based)")
    p.add_argument("--layers", type=Path, help="AniClipart layer JSON (1-based indices)")
    p.add_argument("--rig", type=Path, help="FlexiClip rig.json (keypoints, edges, layers; 0-based)")
    p.add_argument("--auto-rig", action="store_true",
                   help="ignore rig files beside the clipart and build the rig from the silhouette")
    p.add_argument("--max-svg-mb", type=float, default=20.0, help="refuse SVG files larger than this (default 20)")
    p.add_argument("--max-path-commands", type=int, default=200_000,
                   help="refuse SVG files with more path commands than this (default 200000)")


def add_full_animate_arguments(p: argparse.ArgumentParser) -> None:
    """All of ``flexiclip animate``'s arguments (``batch`` derives its job columns from them)."""
    from flexiclip.commands.animate import add_animate_arguments

    add_animate_arguments(p, _add_rig_options)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    parser = argparse.ArgumentParser(prog="flexiclip", description="Animate clipart from a text prompt.")
    parser.add_argument("--version", action="version", version=f"flexiclip {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("prepare", help="rig and mesh a clipart; write rig.json, mesh.npz, mesh.png")
    p.add_argument("clipart", type=Path, help="SVG, PNG, WebP or JPEG clipart")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--size", type=int, default=256, help="canvas size in pixels (default 256)")
    p.add_argument("--min-angle", type=float, default=20.0, help="minimum triangle angle in degrees")
    p.add_argument("--max-area", type=float, default=None, help="maximum triangle area in px² (default: by size)")
    _add_rig_options(p)

    from flexiclip.commands.animate import add_animate_arguments

    add_animate_arguments(sub.add_parser("animate", help="optimise an animation for a prompt"), _add_rig_options)

    p = sub.add_parser("metrics", help="compute MV, TC, GD, DS, AE, VJ (+ CLIP, X-CLIP) of a finished run")
    p.add_argument("run_dir", type=Path, help="run folder written by `flexiclip animate`")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--clip", default=None, help="CLIP model id or folder ('tiny' = tiny random test model)")
    p.add_argument("--xclip", default=None, help="X-CLIP model id or folder ('tiny' = tiny random test model)")
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])

    sub.add_parser("motions", help="list the built-in motions of `animate --motion`")

    from flexiclip.commands.export import add_export_arguments

    add_export_arguments(sub.add_parser("export", help="rebuild a finished run's Lottie/SVG/GIF/MP4 files "
                                        "(no flag: all) without optimising again"))

    p = sub.add_parser("demo", help="offline demo on the bundled example character")
    p.add_argument("--out", type=Path, default=Path("demo_out"), help="output folder (default demo_out)")
    p.add_argument("--steps", type=int, default=None, help="optimisation steps (default: the demo's)")
    p.add_argument("--frames", type=int, default=None, help="number of frames (default 24)")
    p.add_argument("--size", type=int, default=None, help="canvas size in px (default 256; 128 is 4x quicker)")
    from flexiclip.commands.animate import add_threads_option

    add_threads_option(p)

    p = sub.add_parser("ui", help='serve the web app (needs pip install "flexiclip[ui]")')
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=7860, help="port (default 7860)")
    p.add_argument("--workdir", type=Path, default=Path("flexiclip_ui"),
                   help="folder for uploads and runs, one subfolder per browser session (default flexiclip_ui)")
    p.add_argument("--model", default=None,
                   help="text-to-video model (hub id or folder) for text-prompt runs (default: animate's default)")
    p.add_argument("--max-upload-mb", type=float, default=20.0, help="largest accepted upload (default 20)")
    add_threads_option(p)

    from flexiclip.batch.command import add_batch_arguments

    add_batch_arguments(sub.add_parser("batch", help="run many animate jobs from a CSV/JSONL/YAML file, "
                                       "locally or on a Ray cluster"))
    return parser


def _run(args: argparse.Namespace) -> int:
    if args.command == "prepare":
        from flexiclip.commands.prepare import prepare
        from flexiclip.mesh.build_mesh import MeshConfig

        cfg = MeshConfig(min_angle=args.min_angle) if args.max_area is None else MeshConfig(
            min_angle=args.min_angle, max_area=args.max_area)
        res = prepare(args.clipart, args.out, size=args.size, keypoints=args.keypoints,
                      skeleton=args.skeleton, layers=args.layers, rig=args.rig,
                      auto_rig=args.auto_rig, mesh_config=cfg,
                      max_svg_bytes=int(args.max_svg_mb * 1e6), max_path_commands=args.max_path_commands)
        print(f"{res.clipart.name}: {res.clipart.rig.num_keypoints} keypoints ({res.clipart.rig.source} rig), "
              f"{res.mesh.num_faces} faces, {res.mesh.num_vertices} vertices")
        print("\n".join(res.body.summary_lines()))
        print(f"wrote {res.rig_json}, {res.mesh_npz}, {res.mesh_png}")
        return 0
    if args.command == "animate":
        from flexiclip.commands.animate import run_animate

        return run_animate(args)
    if args.command == "metrics":
        from flexiclip.commands.metrics import run_metrics

        return run_metrics(args)
    if args.command == "export":
        from flexiclip.commands.export import run_export

        return run_export(args)
    if args.command == "motions":
        from flexiclip.motion.presets import available_motions

        motions = available_motions()
        width = max(map(len, motions))
        for name, description in motions.items():
            print(f"{name:<{width}}  {description}")
        return 0
    if args.command == "demo":
        from flexiclip.commands.demo import run_demo

        return run_demo(args)
    if args.command == "ui":
        from flexiclip.commands.animate import apply_threads
        from flexiclip.ui import serve

        apply_threads(args.threads)
        serve(args.host, args.port, args.workdir, model=args.model, max_upload_mb=args.max_upload_mb)
        return 0
    if args.command == "batch":
        from flexiclip.batch.command import run_batch

        return run_batch(args, add_full_animate_arguments)
    raise AssertionError(args.command)  # argparse guarantees a known command


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flexiclip`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return _run(args)
    except FlexiClipError as exc:
        msg = " ".join(str(exc).split())  # one line, whatever the message held
        print(f"flexiclip: error: {msg}", file=sys.stderr)
        return exc.exit_code
    except OSError as exc:  # unwritable output folder, disk full, ...
        print(f"flexiclip: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("flexiclip: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
