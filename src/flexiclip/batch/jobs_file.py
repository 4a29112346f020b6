"""Reading a jobs file (CSV, JSONL or YAML) into raw rows with their line numbers.

Formats (one job per row; see docs/batch.md, "Jobs file"):

* ``.csv`` — a header row naming the columns, then one job per line. Empty cells
  mean "not given" (the option's default).
* ``.jsonl`` / ``.ndjson`` — one JSON object per line; blank lines and lines
  starting with ``#`` are ignored.
* ``.yaml`` / ``.yml`` — a list of mappings, or a mapping whose ``jobs`` key holds
  that list.

Nothing here knows the ``animate`` options: rows are plain ``{column: value}``
mappings, checked by :mod:`flexiclip.batch.job_spec`.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from flexiclip.errors import InputError

#: Jobs files larger than this are refused (a jobs file is a list, not data).
MAX_JOBS_FILE_BYTES = 20_000_000

FORMATS = {".csv": "csv", ".jsonl": "jsonl", ".ndjson": "jsonl", ".yaml": "yaml", ".yml": "yaml"}


@dataclass
class RawRow:
    """One row of a jobs file before validation.

    Attributes
    ----------
    line : int
        1-based line of the file where the row starts.
    values : dict or None
        ``{column: value}`` (``None`` values: not given); ``None`` when the row
        could not be read at all (see ``problem``).
    problem : str or None
        Why the row is unreadable (malformed JSON, not a mapping, ...).
    """

    line: int
    values: dict[str, Any] | None
    problem: str | None = None


def read_jobs_file(path: str | Path) -> list[RawRow]:
    """Read the rows of a CSV, JSONL or YAML jobs file.

    Parameters
    ----------
    path : str or Path
        The jobs file; its suffix picks the format.

    Returns
    -------
    list of RawRow
        In file order. Unreadable rows are returned with ``problem`` set, so
        that every bad row can be reported at once.

    Raises
    ------
    flexiclip.errors.InputError
        When the file is missing, too large, not UTF-8, of an unknown format, or
        unreadable as a whole (no CSV header, YAML syntax error, not a list).
    """
    path = Path(path)
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise InputError(f"{path.name}: unknown jobs file format {path.suffix!r}; "
                         "use .csv, .jsonl or .yaml")
    if not path.is_file():
        raise InputError(f"jobs file not found: {path}")
    if path.stat().st_size > MAX_JOBS_FILE_BYTES:
        raise InputError(f"{path.name} is over {MAX_JOBS_FILE_BYTES // 1_000_000} MB; is it really a jobs file?")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read jobs file {path}: {exc}") from None
    rows = {"csv": _read_csv, "jsonl": _read_jsonl, "yaml": _read_yaml}[fmt](text, path.name)
    if not rows:
        raise InputError(f"{path.name} holds no jobs")
    return rows


def _read_csv(text: str, name: str) -> list[RawRow]:
    reader = csv.reader(io.StringIO(text, newline=""))
    header: list[str] | None = None
    rows: list[RawRow] = []
    start = 1
    try:
        for cells in reader:
            line, start = start, reader.line_num + 1  # a quoted cell may span lines
            if not any(c.strip() for c in cells):
                continue
            if header is None:
                header = [c.strip() for c in cells]
                empty = [i + 1 for i, c in enumerate(header) if not c]
                if empty:
                    raise InputError(f"{name} line {line}: header column {empty[0]} has no name")
                continue
            if len(cells) > len(header):
                rows.append(RawRow(line, None, f"{len(cells)} cells but the header names {len(header)} columns"))
                continue
            values = {col: (cell.strip() or None) for col, cell in zip(header, cells)}
            rows.append(RawRow(line, values))
    except csv.Error as exc:
        raise InputError(f"{name} line {reader.line_num}: not valid CSV ({exc})") from None
    if header is None:
        raise InputError(f"{name} is empty; it needs a header row (name,clipart,...) and one row per job")
    return rows


def _read_jsonl(text: str, name: str) -> list[RawRow]:
    rows: list[RawRow] = []
    for line, raw in enumerate(text.splitlines(), start=1):
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        try:
            obj = json.loads(raw)
        except json.JSONDecodeError as exc:
            rows.append(RawRow(line, None, f"not valid JSON ({exc.msg} at column {exc.colno})"))
            continue
        if not isinstance(obj, dict):
            rows.append(RawRow(line, None, f"a job must be a JSON object, not {type(obj).__name__}"))
            continue
        rows.append(RawRow(line, obj))
    return rows


def _read_yaml(text: str, name: str) -> list[RawRow]:
    try:
        loader = yaml.SafeLoader(text)
        try:
            node = loader.get_single_node()
            data = None if node is None else loader.construct_document(node)
        finally:
            loader.dispose()
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        reason = getattr(exc, "problem", None) or exc
        raise InputError(f"{name}{where}: not valid YAML ({reason})") from None
    if isinstance(data, dict) and "jobs" in data and isinstance(node, yaml.MappingNode):
        extra = sorted(str(k) for k in data if k != "jobs")
        if extra:
            raise InputError(f"{name}: unknown top-level keys {', '.join(extra)} (only 'jobs')")
        node = next(v for k, v in node.value if k.value == "jobs")
        data = data["jobs"]
    if not isinstance(data, list) or not isinstance(node, yaml.SequenceNode):
        raise InputError(f"{name}: a YAML jobs file is a list of jobs (or 'jobs:' holding one)")
    rows: list[RawRow] = []
    for item, item_node in zip(data, node.value):
        line = item_node.start_mark.line + 1
        if not isinstance(item, dict):
            rows.append(RawRow(line, None, f"a job must be a mapping, not {type(item).__name__}"))
        else:
            rows.append(RawRow(line, {str(k): v for k, v in item.items()}))
    return rows
