"""Module-level jobs for the helper process tests (a job must be importable by reference)."""

from __future__ import annotations

import logging
import os
import time
import warnings

from flexiclip.errors import InputError


def add(a: int, b: int = 0) -> int:
    return a + b


def pid() -> int:
    return os.getpid()


def fail_input(message: str) -> None:
    raise InputError(message)


def fail_bug() -> None:
    raise ZeroDivisionError("a bug in a job")


def talk(text: str) -> str:
    logging.getLogger("flexiclip.test_helper").warning("warned %s", text)
    warnings.warn(f"careful: {text}", UserWarning, stacklevel=1)
    return text


def sleep(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def die() -> None:
    os._exit(3)


def unpicklable_result() -> object:
    return lambda: None


def slow_write(path: str, started: str) -> None:
    """Write ``path`` atomically, slowly: ``started`` appears once the temporary file is there."""
    from pathlib import Path

    from flexiclip.io_utils import atomic_write

    def write(tmp: Path) -> None:
        tmp.write_text("partial")
        Path(started).write_text("yes")
        time.sleep(30)

    atomic_write(Path(path), write)
