"""Mean ± std of benchmark rows, with NaN and inf kept out of the JSON."""

from __future__ import annotations

import math
import statistics


def mean_std(values: list[float]) -> tuple[float, float]:
    """Mean and (sample) standard deviation; std 0 for one value, NaN for none."""
    if not values:
        return math.nan, math.nan
    return statistics.fmean(values), statistics.stdev(values) if len(values) > 1 else 0.0


def finite_or_none(value: float) -> float | None:
    """``value``, or None for NaN/inf (not JSON numbers)."""
    return value if math.isfinite(value) else None


def group_stats(rows: list[dict], columns: list[str]) -> dict:
    """``{column: [mean, std], "seconds": mean, "n": count}`` over the rows of one table cell group.

    Missing values (None) are skipped; NaN/inf become None (JSON)."""
    entry: dict = {"n": len(rows)}
    for c in columns:
        m, s = mean_std([r[c] for r in rows if r.get(c) is not None])
        entry[c] = [finite_or_none(m), finite_or_none(s)]
    times = [r["seconds"] for r in rows if r.get("seconds") is not None]
    entry["seconds"] = finite_or_none(mean_std(times)[0]) if times else None
    return entry
