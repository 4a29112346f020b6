"""Option groups that several commands share: the rig files, and torch's CPU threads."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_rig_options(p: argparse.ArgumentParser) -> None:
    """The rig and input-limit options of ``prepare`` and ``animate``."""
    p.add_argument("--keypoints", type=Path, help="keypoint file: AniClipart keypoint SVG or rig.json")
    p.add_argument("--skeleton", type=Path, help="AniClipart skeleton file (`i j` per line, 0-based)")
    p.add_argument("--layers", type=Path, help="AniClipart layer JSON (1-based indices)")
    p.add_argument("--rig", type=Path, help="FlexiClip rig.json (keypoints, edges, layers; 0-based)")
    p.add_argument("--auto-rig", action="store_true",
                   help="ignore rig files beside the clipart and build the rig from the silhouette")
    p.add_argument("--max-svg-mb", type=float, default=20.0, help="refuse SVG files larger than this (default 20)")
    p.add_argument("--max-path-commands", type=int, default=200_000,
                   help="refuse SVG files with more path commands than this (default 200000)")


def add_threads_option(p: argparse.ArgumentParser) -> None:
    """``--threads``: CPU threads for torch (0 = automatic, :func:`flexiclip.hardware.default_threads`)."""
    p.add_argument("--threads", type=int, default=0,
                   help="CPU threads for torch (default: cores − 1, at most 4, at least 1)")


def add_background_option(p: argparse.ArgumentParser, default: str | None = "transparent") -> None:
    """``--background``: the GIF's and MP4's background (:mod:`flexiclip.export.background`)."""
    shown = default or "the run's"
    p.add_argument("--background", default=default, metavar="BG",
                   help="GIF/MP4 background: transparent (GIF transparent, edges matted on white; MP4 white), "
                        "transparent:#RRGGBB (matte colour), white or #RRGGBB (opaque); PNG frames and "
                        f"animation.webp keep alpha (default: {shown})")
