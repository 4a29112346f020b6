"""``flexiclip metrics``: animation (and optionally bitmap) metrics of a finished run."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

HELP = "compute MV, TC, GD, DS, AE, VJ (+ CLIP, X-CLIP) of a finished run"
#: What ``run`` imports, loaded first by the console script (:func:`flexiclip.cli.preload_modules`).
PRELOAD = ("flexiclip.api",)

#: Metric → (unit, which direction is better), for the printed table.
METRIC_INFO: dict[str, tuple[str, str]] = {
    "MV": ("px", "higher = livelier"),
    "TC": ("0-255", "lower = steadier"),
    "GD": ("%", "lower = keeps shape"),
    "DS": ("px/frame", "lower = smoother"),
    "AE": ("px²", "higher = livelier"),
    "VJ": ("px/f²", "lower = steadier"),
    "CLIP": ("cosine", "higher = keeps identity"),
    "XCLIP": ("cosine", "higher = matches prompt"),
}


def format_table(metrics: dict) -> str:
    """Human-readable table of a metrics dict."""
    lines = [f"{'metric':<7} {'value':>12}  {'unit':<7} direction"]
    skipped = metrics.get("skipped", {})
    for key, (unit, better) in METRIC_INFO.items():
        value = metrics.get(key)
        shown = f"{value:12.4f}" if isinstance(value, (int, float)) else f"{'—':>12}"
        note = f"  (skipped: {skipped[key]})" if value is None and key in skipped else ""
        lines.append(f"{key:<7} {shown}  {unit:<7} {better}{note}")
    return "\n".join(lines)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``flexiclip metrics``."""
    p.add_argument("run_dir", type=Path, help="run folder written by `flexiclip animate`")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--clip", default=None, help="CLIP model id or folder ('tiny' = tiny random test model)")
    p.add_argument("--xclip", default=None, help="X-CLIP model id or folder ('tiny' = tiny random test model)")
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])


def run(args: argparse.Namespace) -> int:
    """Run ``flexiclip metrics``; returns the exit status."""
    from flexiclip.api import compute_metrics
    from flexiclip.runs.layout import METRICS, require_run_dir

    run_dir = require_run_dir(args.run_dir)
    metrics = compute_metrics(run_dir, clip=args.clip, xclip=args.xclip, device=args.device)
    if args.json:
        print(json.dumps(metrics, indent=2))
    else:
        print(format_table(metrics))
        print(f"wrote {run_dir / METRICS}")
    return 0
