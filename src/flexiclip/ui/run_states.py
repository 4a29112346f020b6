"""A run's states as the page shows them: queued, running, cancelled, failed, done.

:class:`Watched` runs a job in a thread and hands its progress reports to the page's
event as they come (a generator), so the status line always says what the run is doing
now, and the final state is the job's own outcome. It is Gradio-free; ``app`` streams it.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from typing import Generic, TypeVar

from flexiclip.ui.runs import Report

T = TypeVar("T")

#: The states, in the words the status line starts with.
STATES = ("queued", "running", "cancelled", "failed", "done")
#: What the status says between Cancel and the end of the run's step.
CANCELLING = "cancelling: the run stops after its current step"


class Watched(Generic[T]):
    """``job(report)`` in a daemon thread; :meth:`updates` yields ``(text, fraction)`` as it reports,
    and :data:`CANCELLING` once ``cancel`` is set while the job still runs (in the same stream as
    the final state, so a late answer to the Cancel click can never overwrite "cancelled").

    Parameters
    ----------
    job : callable
        ``job(report) -> T``; what it returns is :attr:`result`, what it raises :attr:`error`.
    cancel : threading.Event
        Set when the watcher is closed early (the page went away), so the job stops after its step.
    poll : float
        Seconds between looks at the job.
    """

    def __init__(self, job: Callable[[Report], T], cancel: threading.Event, poll: float = 0.25) -> None:
        self.cancel = cancel
        self.poll = float(poll)
        self.result: T | None = None
        self.error: BaseException | None = None
        self._latest: tuple[str, float | None] = ("queued: waiting for the previous run to finish", None)
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._work, args=(job,), daemon=True)

    def _report(self, text: str, fraction: float | None) -> None:
        with self._lock:
            self._latest = (text, fraction)

    def _work(self, job: Callable[[Report], T]) -> None:
        try:
            self.result = job(self._report)
        except BaseException as exc:  # noqa: BLE001 - handed to the page as the run's outcome
            self.error = exc

    def updates(self) -> Iterator[tuple[str, float | None]]:
        """Start the job and yield each new report until it ends (then :attr:`result` or :attr:`error`)."""
        self._thread.start()
        shown: tuple[str, float | None] | None = None
        try:
            while self._thread.is_alive():
                self._thread.join(self.poll)
                with self._lock:
                    latest = self._latest
                if self.cancel.is_set():  # in this stream, so never after the run's final state
                    latest = (CANCELLING, latest[1])
                if latest != shown:
                    shown = latest
                    yield latest
        finally:
            if self._thread.is_alive():  # closed early: let the job stop, but never leave it running blind
                self.cancel.set()
