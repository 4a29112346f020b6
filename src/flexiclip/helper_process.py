"""A second process for a command's torch-free work, forked before the heavy imports.

A run spends most of its wall time in one core: ``import torch`` (1.2–1.4 s), then the
optimisation (``--threads 1``), then the writers, which hold the GIL. A machine of two or
more cores leaves the others idle. :meth:`HelperProcess.fork` starts one process beside
the command, while the command's heap is still small (no torch, no run data), so the fork
is cheap and its copy-on-write pages few. The command then sends it jobs: module-level
functions and picklable arguments, run one after another, e.g. loading and meshing the
clipart while torch is imported, or half of the export frames while the command draws the
other half (:mod:`flexiclip.train.early_build`, :func:`flexiclip.runs.write.write_run_folder`).

A job's log records and warnings come back with its result and are given to the
command's own logging and ``warnings`` (so ``-v`` and the one-line warnings read as
before); a job's exception is raised again in the command, where it would have been
raised in-process. The helper ends when the command closes it, or when the command
ends (the pipe's end of file), whichever comes first; Ctrl-C is the command's to handle.

Only the console script forks one (:func:`flexiclip.cli.main`), on Linux, and never when
``FLEXICLIP_HELPER=0``: a program or test that calls the library keeps one process.
"""

from __future__ import annotations

import logging
import os
import pickle
import signal
import sys
import time
import traceback
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, Pipe
from typing import Any

from flexiclip.errors import FlexiClipError

#: Environment variable that turns the helper off (``0``).
ENV = "FLEXICLIP_HELPER"
#: Seconds :meth:`HelperProcess.close` waits for a job it cut short to unwind before killing it.
CLOSE_WAIT_S = 2.0


class HelperLost(RuntimeError):
    """The helper process ended before answering (killed, or out of memory)."""


@dataclass
class _Answer:
    """What the helper sends back for a job."""

    value: Any = None
    error: BaseException | None = None
    records: list[logging.LogRecord] = field(default_factory=list)
    warned: list[tuple[str, type[Warning], str, int]] = field(default_factory=list)


class HelperJob:
    """A job sent to a :class:`HelperProcess`; :meth:`result` waits for its answer."""

    def __init__(self, helper: HelperProcess) -> None:
        self._helper = helper
        self._answer: _Answer | None = None

    @property
    def done(self) -> bool:
        """Whether the answer has been received."""
        return self._answer is not None

    def result(self) -> Any:
        """The job's return value, once the helper has run it.

        Its log records and warnings are emitted here, in the calling process.

        Raises
        ------
        HelperLost
            The helper ended without answering.
        BaseException
            Whatever the job raised.
        """
        if self._answer is None:
            self._answer = self._helper._receive()
        answer = self._answer
        for record in answer.records:
            logging.getLogger(record.name).handle(record)
        for message, category, filename, lineno in answer.warned:
            warnings.warn_explicit(message, category, filename, lineno)
        answer.records, answer.warned = [], []
        if answer.error is not None:
            raise answer.error
        return answer.value


class HelperProcess:
    """One forked process that runs the jobs sent to it, in order, one at a time.

    At most one job is in flight: :meth:`submit` first receives the answer of the one
    before (kept for its :meth:`HelperJob.result`), so neither side can block the other
    on a full pipe.
    """

    def __init__(self, conn: Connection, pid: int) -> None:
        self._conn, self.pid = conn, pid
        self._pending: HelperJob | None = None
        self._closed = False

    @classmethod
    def fork(cls) -> HelperProcess | None:
        """Fork the helper; ``None`` where there is none to have (not Linux, ``FLEXICLIP_HELPER=0``,
        one CPU, or the fork failed)."""
        if not sys.platform.startswith("linux") or os.environ.get(ENV, "1") == "0" or _usable_cpus() < 2:
            return None
        ours, theirs = Pipe()
        try:
            pid = os.fork()
        except OSError:
            ours.close()
            theirs.close()
            return None
        if pid == 0:  # the helper
            ours.close()
            code = 0
            try:
                _serve(theirs)
            except BaseException:  # noqa: BLE001 (the helper must never return into the command's code)
                code = 1
            finally:
                os._exit(code)
        theirs.close()
        return cls(ours, pid)

    def submit(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> HelperJob:
        """Send ``fn(*args, **kwargs)`` to the helper (``fn`` a module-level function).

        Raises
        ------
        HelperLost
            The helper has ended (or was closed).
        """
        pending = self._pending
        if pending is not None and not pending.done:
            pending._answer = self._receive()
        if self._closed:
            raise HelperLost("the helper process was closed")
        job = HelperJob(self)
        try:
            self._conn.send((fn, args, kwargs))
        except (OSError, EOFError) as exc:
            self.close()
            raise HelperLost(f"the helper process ended ({exc})") from None
        self._pending = job
        return job

    def _receive(self) -> _Answer:
        if self._closed:
            raise HelperLost("the helper process was closed")
        try:
            answer = self._conn.recv()
        except (OSError, EOFError):
            self.close()
            raise HelperLost("the helper process ended before answering") from None
        self._pending = None
        assert isinstance(answer, _Answer)
        return answer

    def close(self) -> None:
        """End the helper and reap it; safe to call twice. A job still running, whose answer
        nobody will read, is cut short: ``SIGTERM`` unwinds it (its ``finally`` blocks run), and
        after :data:`CLOSE_WAIT_S` ``SIGKILL`` ends it."""
        if self._closed:
            return
        self._closed = True
        running = self._pending is not None and not self._pending.done
        if running:  # SIGTERM ends the job as an exception would: its temporary files are removed
            _signal(self.pid, signal.SIGTERM)
        self._conn.close()  # the helper's end of file: it returns
        deadline = time.monotonic() + (CLOSE_WAIT_S if running else 60.0)
        while True:
            try:
                if os.waitpid(self.pid, os.WNOHANG)[0]:
                    return
            except ChildProcessError:
                return
            if time.monotonic() > deadline:  # stuck in a long C call: killed
                _signal(self.pid, signal.SIGKILL)
                deadline = float("inf")
            time.sleep(0.002)


def _signal(pid: int, sig: int) -> None:
    try:
        os.kill(pid, sig)
    except ProcessLookupError:
        pass


def _usable_cpus() -> int:
    """CPUs this process may run on (its affinity mask, where the platform has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


class _Collect(logging.Handler):
    """The helper's log handler: keeps each record, its message made, to send back."""

    def __init__(self) -> None:
        super().__init__()
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        record.msg, record.args = record.getMessage(), None
        if record.exc_info:
            record.exc_text = logging.Formatter().formatException(record.exc_info)
            record.exc_info = None
        self.records.append(record)


def _portable(exc: BaseException) -> BaseException:
    """``exc`` if it survives pickling, else a :class:`RuntimeError` with its text and traceback."""
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:  # noqa: BLE001 (any unpicklable exception is replaced)
        return RuntimeError(f"{type(exc).__name__}: {exc} (in the helper process)\n"
                            + "".join(traceback.format_exception(exc)))


def _exit_on_term(signum: int, frame: object) -> None:
    raise SystemExit(1)


def _serve(conn: Connection) -> None:
    """The helper's loop: run each job received, send back its answer, until ``None`` or end of file."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the command's; the closed pipe ends us
    signal.signal(signal.SIGTERM, _exit_on_term)  # a job cut short unwinds (atomic writes clean up)
    root = logging.getLogger()
    collect = _Collect()
    root.handlers = [collect]
    while True:
        try:
            job = conn.recv()
        except (OSError, EOFError):
            return
        if job is None:
            return
        fn, args, kwargs = job
        answer = _Answer()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")  # the command's filters decide, when they are re-issued
            try:
                answer.value = fn(*args, **kwargs)
            except BaseException as exc:  # noqa: BLE001 (sent back, raised in the command)
                add_note = getattr(exc, "add_note", None)  # (Python 3.11 on)
                if add_note is not None and not isinstance(exc, FlexiClipError):  # a bug: keep where it happened
                    add_note("in the helper process:\n" + "".join(traceback.format_exception(exc)).rstrip())
                answer.error = _portable(exc)
        answer.records, collect.records = collect.records, []
        answer.warned = [(str(w.message), w.category, w.filename, w.lineno) for w in caught]
        try:
            conn.send(answer)
        except (OSError, EOFError):
            return
        except Exception as exc:  # noqa: BLE001 (an unpicklable result)
            conn.send(_Answer(error=RuntimeError(f"the helper could not send its result back: {exc}")))
