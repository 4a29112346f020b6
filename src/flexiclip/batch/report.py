"""The batch report: ``DIR/summary.csv``, ``DIR/summary.json`` and the final table."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from flexiclip.batch.run_job import JobResult
from flexiclip.io_utils import atomic_write_text, inside
from flexiclip.metrics.run_metrics import METRIC_KEYS

#: Columns of ``summary.csv`` (and keys of each job in ``summary.json``).
SUMMARY_COLUMNS = ("name", "status", "seconds", "steps", "error", *METRIC_KEYS)


def summary_row(result: JobResult) -> dict[str, Any]:
    """One job as a ``{column: value}`` mapping (metrics None where not computed)."""
    row: dict[str, Any] = {"name": result.name, "status": result.status, "seconds": round(result.seconds, 3),
                           "steps": result.steps, "error": result.error}
    for key in METRIC_KEYS:
        value = result.metrics.get(key)
        row[key] = None if value is None else float(value)
    return row


def write_summary(out_dir: Path, results: Sequence[JobResult], jobs_file: Path | None = None) -> tuple[Path, Path]:
    """Write ``summary.csv`` and ``summary.json`` in ``out_dir`` (atomically).

    Parameters
    ----------
    out_dir : Path
        The batch's output folder; nothing is written elsewhere.
    results : sequence of JobResult
        One per job, in jobs-file order.
    jobs_file : Path, optional
        Recorded in ``summary.json``.

    Returns
    -------
    (Path, Path)
        The CSV and JSON files.
    """
    rows = [summary_row(r) for r in results]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=SUMMARY_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: "" if v is None else v for k, v in row.items()})
    csv_path = atomic_write_text(inside(out_dir, "summary.csv"), buf.getvalue())
    counts = {s: sum(r["status"] == s for r in rows) for s in ("done", "failed")}
    doc = {"jobs_file": None if jobs_file is None else str(jobs_file), **counts, "jobs": rows}
    json_path = atomic_write_text(inside(out_dir, "summary.json"), json.dumps(doc, indent=2, allow_nan=False) + "\n")
    return csv_path, json_path


def format_table(results: Sequence[JobResult], width: int = 60) -> str:
    """The final table: one line per job (status, time, steps, main metrics, error)."""
    name_w = max([4, *(len(r.name) for r in results)])
    lines = [f"{'name':<{name_w}}  {'status':<6} {'seconds':>8} {'steps':>6} {'MV':>8} {'GD':>7}  error"]
    for r in results:
        mv, gd = r.metrics.get("MV"), r.metrics.get("GD")
        status = "done*" if r.skipped else r.status
        error = r.error if len(r.error) <= width else r.error[: width - 1] + "…"
        lines.append(f"{r.name:<{name_w}}  {status:<6} {r.seconds:8.1f} {r.steps:6d} "
                     f"{'—' if mv is None else f'{mv:.3f}':>8} {'—' if gd is None else f'{gd:.2f}':>7}  {error}")
    done = sum(r.status == "done" for r in results)
    skipped = sum(r.skipped for r in results)
    lines.append(f"{done} done ({skipped} from an earlier run, marked *), {len(results) - done} failed")
    return "\n".join(lines)
