"""Markdown tables of benchmark metrics: a mean row per method, then one row per clipart and method."""

from __future__ import annotations

import math
import statistics
from typing import Any

from benchmarks._lib.stats import mean_std

REFERENCE = "target"
"""Row name of the target motion's own metrics (a reference, not a method)."""

ARROW = {"higher": "↑", "lower": "↓"}
BETTER = {"MV": "higher", "TC": "lower", "GD": "lower", "DS": "lower", "AE": "higher", "CLIP": "higher",
          "XCLIP": "higher", "err": "lower"}
LABEL = {"XCLIP": "X-CLIP", "err": "err"}


def metric_columns(rows: list[dict[str, Any]]) -> list[str]:
    """Metric columns present (a metric that is None in every row is left out)."""
    cols = [k for k in ("MV", "TC", "GD", "DS", "AE", "CLIP", "XCLIP", "err")
            if any(r.get(k) is not None for r in rows)]
    return cols


def header(cols: list[str]) -> str:
    """``MV ↑`` … for the table head."""
    return " | ".join(f"{LABEL.get(c, c)} {ARROW[BETTER[c]]}" for c in cols)


def fmt(value: Any, digits: int = 3) -> str:
    return "—" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def markdown_table(rows: list[dict[str, Any]], methods: list[str]) -> str:
    """Means per method (the target's own metrics first), then one row per clipart and method."""
    cols = metric_columns(rows)
    order = ([REFERENCE] if any(r["method"] == REFERENCE for r in rows) else []) + list(methods)

    def secs(value: Any) -> str:
        return "—" if value is None else fmt(value, 1)

    lines = [f"| method | {header(cols)} | time s |", "|---" * (len(cols) + 2) + "|"]
    for m in order:
        mine = [r for r in rows if r["method"] == m]
        vals = [fmt(mean_std([r[c] for r in mine if r.get(c) is not None])[0]) for c in cols]
        times = [r["seconds"] for r in mine if r.get("seconds") is not None]
        name = f"*{m} (reference)*" if m == REFERENCE else f"**{m}**"
        lines.append(f"| {name} (mean of {len(mine)}) | " + " | ".join(vals)
                     + f" | {secs(mean_std(times)[0] if times else None)} |")
    lines += ["", f"| clipart | motion | method | {header(cols)} | time s |", "|---" * (len(cols) + 4) + "|"]
    for r in sorted(rows, key=lambda r: (r["clipart"], order.index(r["method"]))):
        lines.append(f"| {r['clipart']} | {r.get('motion') or '—'} | {r['method']} | "
                     + " | ".join(fmt(r.get(c)) for c in cols) + f" | {secs(r.get('seconds'))} |")
    static = {r["clipart"]: r["static_err"] for r in rows if r.get("static_err") is not None}
    if static:
        lines += ["", "err of the motionless clipart (rest pose every frame): "
                  + ", ".join(f"{k} {v:.3f}" for k, v in static.items())
                  + f" (mean {statistics.fmean(static.values()):.3f})."]
    return "\n".join(lines)
