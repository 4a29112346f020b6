"""``flexiclip export RUN_DIR``: rebuild a finished run's animation files without optimising.

Reads the run's ``config.yaml`` (clipart path, size, fps, render settings),
``mesh.npz`` (rest mesh with the SVG point binding), ``rig.json`` and
``meshes.npz`` (the per-frame vertices), reloads the clipart, and rewrites the
chosen exports through the same writers as ``flexiclip animate``
(:func:`flexiclip.api.export_run`), atomically and only inside the run folder.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from flexiclip.commands.options import add_background_option, add_threads_option

HELP = ("rebuild a finished run's Lottie/SVG/GIF/MP4/WebP files (no flag: all) without optimising again; "
        "--spritesheet, --telegram for game engines and stickers")
#: What ``run`` imports, loaded first by the console script (:func:`flexiclip.cli.preload_modules`).
PRELOAD = ("flexiclip.api",)

#: Flag → what it rebuilds (the export kinds of ``flexiclip.runs.write.write_exports``).
EXPORT_FLAGS = {"lottie": "animation.json", "svg": "frames/*.svg + animation.svg",
                "gif": "animation.gif + frames/*.png", "mp4": "animation.mp4 + frames/*.png",
                "webp": "animation.webp + frames/*.png"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``flexiclip export``."""
    p.add_argument("run_dir", type=Path, help="run folder written by `flexiclip animate`")
    for kind, files in EXPORT_FLAGS.items():
        p.add_argument(f"--{kind}", action="store_true", help=f"rebuild {files}")
    p.add_argument("--clipart", type=Path, default=None,
                   help="the run's clipart, when it has moved since the run (default: the path in config.yaml)")
    p.add_argument("--spritesheet", action="store_true",
                   help="write animation_sheet.png + .json (TexturePacker hash: Phaser, PixiJS) + .tres (Godot 4)")
    p.add_argument("--telegram", action="store_true",
                   help="write animation.tgs (Telegram animated sticker, vector runs) and animation_sticker.webm "
                        "(video sticker)")
    add_background_option(p, default=None)
    add_threads_option(p)


def run(args: argparse.Namespace) -> int:
    """``flexiclip export``: prints one line per file written."""
    from flexiclip.api import export_run
    from flexiclip.hardware import apply_threads
    from flexiclip.runs.layout import ANIMATION_FILES
    from flexiclip.runs.write import EXPORT_KINDS

    apply_threads(args.threads)
    extras = args.spritesheet or args.telegram
    kinds = tuple(k for k in EXPORT_KINDS if getattr(args, k, False)) or (() if extras else EXPORT_KINDS)
    if kinds:
        written = export_run(args.run_dir, kinds, clipart=args.clipart, background=args.background)
        if not written:
            print(f"{args.run_dir}: nothing to export (vector exports need an SVG clipart)")
        kind_of = {name: kind for kind, name in ANIMATION_FILES.items()}
        for path in written:
            print(f"wrote {kind_of[path.name]}: {path}")
    if args.spritesheet:
        from flexiclip.runs.extras import run_spritesheet

        sheet = run_spritesheet(args.run_dir)
        print(f"wrote spritesheet: {sheet.atlas}, {sheet.json.name}, {sheet.godot.name}")
    if args.telegram:
        from flexiclip.runs.extras import run_telegram

        paths, report = run_telegram(args.run_dir)
        if report is None:
            print(f"{args.run_dir}: no animation.json (a raster clipart): no .tgs, only the video sticker")
        else:
            print(f"wrote telegram: {paths[0]} ({report.bytes / 1024:.1f} KB, {report.seconds:.2f} s at 30 fps, "
                  f"{report.decimals} decimals, keyframe step {report.keyframe_step}: moves points by "
                  f"<= {report.rounding_px:.3g} px at 512 px"
                  f"{'; validator: ' + '; '.join(report.problems) if report.problems else ''})")
        print(f"wrote telegram: {paths[-1]} ({paths[-1].stat().st_size / 1024:.1f} KB)")
    return 0
