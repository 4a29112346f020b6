"""JSON output of the benchmarks: printed objects, one-line rows and results files."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def print_json(doc: Any, indent: int | None = 2) -> None:
    """Print ``doc`` as JSON on stdout (what every benchmark ends with)."""
    print(json.dumps(doc, indent=indent), flush=True)


def json_row(row: dict[str, Any]) -> str:
    """One result row as a JSON line: NaN refused, other objects as their ``str``."""
    return json.dumps(row, allow_nan=False, default=str)


def write_json(path: Path, doc: Any) -> Path:
    """Write ``doc`` to ``path`` as indented JSON (NaN refused, other objects as ``str``); returns ``path``."""
    path.write_text(json.dumps(doc, indent=2, allow_nan=False, default=str) + "\n", encoding="utf-8")
    return path
