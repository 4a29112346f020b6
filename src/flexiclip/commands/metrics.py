"""``flexiclip metrics``: animation (and optionally bitmap) metrics of a finished run."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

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


def _model(name: str | None, kind: str, device: str):
    """``None``, a tiny test model (``tiny``) or a pretrained one (hub id / folder)."""
    if name is None:
        return None
    if kind == "clip":
        from flexiclip.metrics.clip_identity import ClipIdentity

        return ClipIdentity.from_spec(name, device)
    from flexiclip.metrics.xclip_alignment import XClipAlignment

    return XClipAlignment.from_spec(name, device)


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


def run_metrics(args: argparse.Namespace) -> int:
    """Run ``flexiclip metrics``; returns the exit status."""
    import torch

    from flexiclip.metrics.run_metrics import compute_run_metrics, require_run_dir, write_metrics_json

    run_dir = Path(args.run_dir)
    require_run_dir(run_dir)
    device = ("cuda" if torch.cuda.is_available() else "cpu") if args.device == "auto" else args.device
    metrics = compute_run_metrics(run_dir, clip=_model(args.clip, "clip", device),
                                  xclip=_model(args.xclip, "xclip", device))
    path = write_metrics_json(run_dir, metrics)
    if args.json:
        print(json.dumps(metrics, indent=2))
    else:
        print(format_table(metrics))
        print(f"wrote {path}")
    return 0
