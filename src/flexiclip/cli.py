"""The ``flexiclip`` command line: the table of sub-commands, and its error handling.

Each sub-command is a module of :mod:`flexiclip.commands` with ``HELP`` (its line in
``flexiclip --help``), ``add_arguments(parser)``, ``run(args) -> int`` and optionally
``PRELOAD`` (the modules its ``run`` imports, see :func:`preload_modules`) and
``start_early(args)`` (work started before those imports, given to ``run(args, early)``:
``flexiclip animate``'s helper process, :mod:`flexiclip.helper_process`). User
mistakes end with one line on stderr (``flexiclip: error: ...``) and exit status 2,
never a traceback.
"""

from __future__ import annotations

import argparse
import atexit
import gc
import importlib
import logging
import os
import sys
import threading
from collections.abc import Sequence
from types import ModuleType

from flexiclip import __version__
from flexiclip.commands import animate, batch, demo, export, metrics, motions, prepare, ui
from flexiclip.errors import FlexiClipError

#: Sub-command → its module, in the order ``flexiclip --help`` lists them.
COMMANDS: dict[str, ModuleType] = {
    "prepare": prepare, "animate": animate, "metrics": metrics, "motions": motions, "export": export,
    "demo": demo, "ui": ui, "batch": batch,
}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    parser = argparse.ArgumentParser(prog="flexiclip", description="Animate clipart from a text prompt.")
    parser.add_argument("--version", action="version", version=f"flexiclip {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, command in COMMANDS.items():
        command.add_arguments(sub.add_parser(name, help=command.HELP))
    return parser


class _Lines(logging.Formatter):
    """Warnings as the command's own one-line ``flexiclip: warning: ...``; details (``-v``) with their logger."""

    def format(self, record: logging.LogRecord) -> str:
        if record.levelno >= logging.WARNING:
            return "flexiclip: warning: " + " ".join(record.getMessage().split())
        return f"{record.levelname} {record.name}: {record.getMessage()}"


class _Once(logging.Filter):
    """Each warning line once per command (a label warning repeated by every motion preview)."""

    def __init__(self) -> None:
        super().__init__()
        self.seen: set[str] = set()

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno < logging.WARNING or record.levelno >= logging.ERROR:
            return True
        text = record.getMessage()
        if text in self.seen:
            return False
        self.seen.add(text)
        return True


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flexiclip`` console script; returns the exit status.

    Called without ``argv`` (the console script reads ``sys.argv``), it ends the process
    itself once the command is done, through :func:`exit_at_once`; called with ``argv``
    (tests, other programs) it returns.
    """
    status = run_command(argv, preload=argv is None)
    if argv is None:
        exit_at_once(status)
    return status


def preload_modules(names: Sequence[str]) -> None:
    """Import ``names`` with Python's cyclic garbage collector paused, then freeze what they made.

    Importing torch, scipy and the package makes a few hundred thousand objects that live
    until the process ends. While they are made, the collector runs full collections over
    the growing heap: 0.25–0.45 s of every command (``gc.callbacks``). Paused, it does
    none; frozen (:func:`gc.freeze`), those objects are left out of every later
    collection, so the ones a run makes are collected as usual and cheaply. The console
    script calls this once, before the command runs; a module that cannot be imported
    (an extra not installed) is skipped, and the command reports it itself.

    Parameters
    ----------
    names : sequence of str
        Module names.
    """
    if not names:
        return
    enabled = gc.isenabled()
    gc.disable()
    try:
        for name in names:
            try:
                importlib.import_module(name)
            except ImportError:
                continue
    finally:
        gc.freeze()
        if enabled:
            gc.enable()


def exit_at_once(status: int) -> None:
    """End the process with ``status`` now, skipping the interpreter's teardown.

    Once torch is imported, Python's shutdown spends 0.6–1 s of a command's wall time
    garbage-collecting and freeing every module's objects (``perf``: ``gc_collect_main``),
    which nothing needs. Nothing the command made is lost: the ``atexit`` handlers run
    first (logging's flush, coverage's save, ...) and standard output and error are
    flushed. While another non-daemon thread still runs, this returns and the process
    exits the usual way, after that thread.

    Parameters
    ----------
    status : int
        The exit status.
    """
    main_thread = threading.main_thread()
    if any(t is not main_thread and not t.daemon and t.is_alive() for t in threading.enumerate()):
        return
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):  # a closed pipe or stream, or none at all
            pass
    os._exit(status)


def run_command(argv: Sequence[str] | None = None, preload: bool = False) -> int:
    """Parse ``argv`` (``None``: ``sys.argv``), run the sub-command and return its exit status.

    ``preload`` first calls the command's ``start_early`` (the helper process) and imports
    its ``PRELOAD`` modules through :func:`preload_modules` (the console script does; a
    program or test calling this keeps one process and its own heap unfrozen).
    """
    args = build_parser().parse_args(argv)
    options = vars(args)  # the sub-command's own options are left in ``args``
    command, verbose = COMMANDS[options.pop("command")], options.pop("verbose")
    handler = logging.StreamHandler()
    handler.setFormatter(_Lines())
    handler.addFilter(_Once())
    logging.basicConfig(level=logging.INFO if verbose else logging.WARNING, handlers=[handler])
    early = None
    try:
        if preload:
            start_early = getattr(command, "start_early", None)
            early = start_early(args) if start_early is not None else None
            preload_modules(getattr(command, "PRELOAD", ()))
        return command.run(args) if early is None else command.run(args, early)
    except FlexiClipError as exc:
        msg = " ".join(str(exc).split())  # one line, whatever the message held
        print(f"flexiclip: error: {msg}", file=sys.stderr)
        return exc.exit_code
    except OSError as exc:  # unwritable output folder, disk full, ...
        print(f"flexiclip: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("flexiclip: interrupted", file=sys.stderr)
        return 130
    finally:
        if early is not None:
            early.close()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
