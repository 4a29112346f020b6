"""Checking jobs-file rows against ``flexiclip animate``'s own argument parser.

The options a job may set are *derived* from the parser that ``flexiclip
animate`` uses (built by the caller and passed in as a function that adds the
arguments), so an option added to ``animate`` is accepted in jobs files at once,
with the same type checks and choices. Each row becomes the ``argparse``
namespace that ``flexiclip animate CLIPART --out DIR/NAME [options]`` would
have produced; it is then checked by :meth:`RunConfig.validate` like a command
line would be.
"""

from __future__ import annotations

import argparse
import difflib
import hashlib
import json
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flexiclip.batch.jobs_file import RawRow
from flexiclip.errors import FlexiClipError

#: Options of ``animate`` that the batch sets itself; a job may not give them.
BATCH_OWNED = {
    "out": "the batch writes each job to DIR/NAME",
    "resume": "a rerun of the batch resumes interrupted jobs by itself",
    "overwrite": "the batch never replaces a finished run; delete DIR/NAME to redo it",
    "no_progress": "the batch shows one progress bar over jobs",
    "threads": "use --cpus-per-job",
    "help": "not a job option",
    "version": "not a job option",
}

#: Options that do not change what a job computes (left out of its fingerprint).
NOT_FINGERPRINTED = ("device",)

#: Names of the files the batch writes in DIR itself (no job may be called so).
RESERVED_NAMES = {"summary.csv", "summary.json"}

_SAFE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")
_TRUE = {"true", "yes", "on", "1"}
_FALSE = {"false", "no", "off", "0"}


class _ParseError(Exception):
    """Raised by :class:`_RaisingParser` instead of exiting."""


class _RaisingParser(argparse.ArgumentParser):
    def error(self, message: str):  # type: ignore[override]
        raise _ParseError(message)


@dataclass
class Job:
    """A valid job: what ``flexiclip animate`` would run for one row.

    Attributes
    ----------
    name : str
        Unique, folder-safe name; the run folder is ``args.out`` = ``DIR/NAME``.
    line : int
        Line of the jobs file the row starts on.
    args : argparse.Namespace
        The parsed ``animate`` options (paths resolved against the jobs file).
    options : dict
        The options the row (or a command-line default) gave, as ``--option``
        tokens' values; shown in ``batch_job.json``.
    fingerprint : str
        Hash of the options that decide the result (not ``device``): a run
        folder made for other options is never mistaken for this job's.
    crash_once : bool
        Test hook (``FLEXICLIP_BATCH_CRASH_ONCE=1``): the job's process exits
        hard after its first checkpoint, on the first attempt only.
    clip, xclip : str or None
        The batch's CLIP / X-CLIP models (``--clip`` / ``--xclip``) for the job's
        metrics; None leaves that metric empty. Not part of the fingerprint.
    """

    name: str
    line: int
    args: argparse.Namespace
    options: dict[str, Any]
    fingerprint: str
    crash_once: bool = False
    clip: str | None = None
    xclip: str | None = None

    @property
    def config_options(self) -> dict[str, Any]:
        """The parsed options that make the job's :class:`~flexiclip.train.config.RunConfig`
        (:meth:`~flexiclip.train.config.RunConfig.from_options`)."""
        return config_options(self.args)


def config_options(args: argparse.Namespace) -> dict[str, Any]:
    """The options of a parsed ``animate`` namespace that map onto the config (:data:`~flexiclip.train.options.OPTIONS`)."""
    from flexiclip.train.options import OPTIONS

    return {k: v for k, v in vars(args).items() if k in OPTIONS}


@dataclass
class InvalidRow:
    """A row that cannot run: its line, its name when it has one, and why."""

    line: int
    name: str | None
    reason: str


@dataclass
class JobSchema:
    """The job columns accepted: ``name``, ``clipart`` and ``animate``'s options.

    Parameters
    ----------
    add_animate_arguments : callable
        ``f(parser)`` adding ``flexiclip animate``'s arguments to ``parser``
        (:func:`flexiclip.commands.animate.add_arguments`).
    """

    add_animate_arguments: Callable[[argparse.ArgumentParser], None]
    parser: argparse.ArgumentParser = field(init=False)
    actions: dict[str, argparse.Action] = field(init=False)

    def __post_init__(self) -> None:
        self.parser = _RaisingParser(prog="flexiclip animate", add_help=False)
        self.add_animate_arguments(self.parser)
        self.actions = {a.dest: a for a in self.parser._actions if a.option_strings}

    @property
    def options(self) -> list[str]:
        """Option columns a job may set (``animate``'s, less :data:`BATCH_OWNED`)."""
        return sorted(d for d in self.actions if d not in BATCH_OWNED)

    def is_path(self, dest: str) -> bool:
        """Whether the option holds a file or folder path (resolved against the jobs file)."""
        return self.actions[dest].type is Path


def normalise_column(column: str) -> str:
    """``--no-temporal`` / ``no-temporal`` / ``No_Temporal`` → ``no_temporal``."""
    return column.strip().lstrip("-").replace("-", "_").lower()


def _tokens(action: argparse.Action, value: Any) -> list[str]:
    """Command-line tokens giving ``value`` to ``action``; raises ``ValueError``."""
    option = max(action.option_strings, key=len)
    if action.nargs == 0:  # a flag such as --no-temporal
        if isinstance(value, bool):
            on = value
        elif isinstance(value, str) and value.strip().lower() in _TRUE | _FALSE:
            on = value.strip().lower() in _TRUE
        else:
            raise ValueError(f"{option} is a flag: give true or false, not {value!r}")
        return [option] if on else []
    if isinstance(value, bool) or isinstance(value, (list, dict)):
        raise ValueError(f"{option} takes one value, not {value!r}")
    return [f"{option}={value}"]  # '=' keeps values such as '-0.5' from looking like options


def _fingerprint(options: Mapping[str, Any]) -> str:
    kept = {k: v for k, v in sorted(options.items()) if k not in NOT_FINGERPRINTED}
    return hashlib.sha256(json.dumps(kept, sort_keys=True).encode()).hexdigest()[:16]


def check_name(name: Any) -> str:
    """Return ``name`` if it is safe as a folder name, else raise ``ValueError``."""
    if not isinstance(name, (str, int)) or isinstance(name, bool) or str(name).strip() == "":
        raise ValueError("missing 'name'")
    text = str(name).strip()
    if not _SAFE_NAME.match(text) or text.endswith("."):
        raise ValueError(f"name {text!r} is not safe as a folder name (letters, digits, '.', '_', '-'; "
                         "starting with a letter or digit; at most 100 characters)")
    if text.lower() in RESERVED_NAMES:
        raise ValueError(f"name {text!r} is reserved for the batch's own files")
    return text


def _check_motion_name(name: str | None) -> None:
    """A built-in ``motion`` must exist (as :meth:`RunConfig.validate` checks, with a "did you mean")."""
    if not name:
        return
    from flexiclip.motion.presets import available_motions

    known = available_motions()
    if name not in known:
        close = difflib.get_close_matches(name, list(known), n=1)
        hint = f"did you mean '{close[0]}'? " if close else ""
        raise ValueError(f"unknown motion {name!r}; {hint}built-in motions: {', '.join(sorted(known))}")


def build_job(row: RawRow, schema: JobSchema, base: Path, out_dir: Path,
              defaults: Mapping[str, Any]) -> Job:
    """Turn one row into a :class:`Job`; raises ``ValueError`` with the reason.

    Parameters
    ----------
    row : RawRow
        A row of the jobs file.
    schema : JobSchema
        The accepted columns.
    base : Path
        Folder relative paths are resolved against (the jobs file's).
    out_dir : Path
        The batch's output folder; the job runs in ``out_dir / name``.
    defaults : mapping
        Option values used where the row gives none (``{"device": "cpu"}``).
    """
    if row.values is None:
        raise ValueError(row.problem or "unreadable row")
    values = {normalise_column(k): v for k, v in row.values.items()}
    name = check_name(values.pop("name", None))
    clipart = values.pop("clipart", None)
    if clipart is None or (isinstance(clipart, str) and not clipart.strip()):
        raise ValueError("missing 'clipart'")
    if not isinstance(clipart, str):
        raise ValueError(f"'clipart' must be a path, not {clipart!r}")
    given = {k: v for k, v in values.items() if v is not None}
    for key in given:
        if key in BATCH_OWNED:
            raise ValueError(f"option '{key}' cannot be set in a jobs file: {BATCH_OWNED[key]}")
        if key not in schema.actions:
            close = difflib.get_close_matches(key, schema.options, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise ValueError(f"unknown option '{key}' (not an option of `flexiclip animate`){hint}")
    options: dict[str, Any] = {k: v for k, v in defaults.items() if k not in given}
    options.update(given)

    def resolve(value: str) -> str:
        path = Path(str(value).strip()).expanduser()
        return str(path if path.is_absolute() else (base / path).resolve())

    clipart = resolve(clipart)
    if not Path(clipart).is_file():
        raise ValueError(f"clipart not found: {clipart}")
    argv = [clipart, "--out", str(Path(out_dir) / name)]
    for key, value in options.items():
        action = schema.actions[key]
        if schema.is_path(key) and action.nargs != 0:
            if not isinstance(value, str) or not value.strip():
                raise ValueError(f"'{key}' must be a path, not {value!r}")
            value = options[key] = resolve(value)
            if not Path(value).exists():
                raise ValueError(f"{key}: not found: {value}")
        argv += _tokens(action, value)
    try:
        args = schema.parser.parse_args(argv)
    except _ParseError as exc:
        raise ValueError(str(exc)) from None
    from flexiclip.train.config import RunConfig

    _check_motion_name(getattr(args, "motion", None))  # before validate(): with a "did you mean"
    try:
        RunConfig.from_options(config_options(args)).validate()
    except FlexiClipError as exc:
        raise ValueError(" ".join(str(exc).split())) from None
    options = {"clipart": clipart, **options}
    return Job(name=name, line=row.line, args=args, options=options, fingerprint=_fingerprint(options))


def validate_jobs(rows: list[RawRow], schema: JobSchema, jobs_file: Path, out_dir: Path,
                  defaults: Mapping[str, Any] | None = None) -> tuple[list[Job], list[InvalidRow]]:
    """Check every row before anything runs.

    Parameters
    ----------
    rows : list of RawRow
        From :func:`flexiclip.batch.jobs_file.read_jobs_file`.
    schema : JobSchema
        The accepted columns.
    jobs_file : Path
        The jobs file (relative paths resolve against its folder).
    out_dir : Path
        The batch's output folder.
    defaults : mapping, optional
        Command-line defaults for options a row leaves out.

    Returns
    -------
    jobs : list of Job
        The valid rows, in file order.
    invalid : list of InvalidRow
        One entry per bad row (missing column, bad value, duplicate name, ...).
    """
    base = Path(jobs_file).resolve().parent
    jobs: list[Job] = []
    invalid: list[InvalidRow] = []
    seen: dict[str, int] = {}
    for row in rows:
        raw_name = (row.values or {}).get("name")
        shown = None if raw_name is None else str(raw_name).strip()
        key = (shown or "").lower()  # case-insensitive file systems would merge 'A' and 'a'
        if key and key in seen:
            invalid.append(InvalidRow(row.line, shown, f"duplicate name {shown!r} (first on line {seen[key]})"))
            continue
        if key:
            seen[key] = row.line
        try:
            jobs.append(build_job(row, schema, base, Path(out_dir), defaults or {}))
        except ValueError as exc:
            invalid.append(InvalidRow(row.line, shown, str(exc)))
    return jobs, invalid
