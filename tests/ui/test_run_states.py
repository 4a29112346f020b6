"""A run's states as its own stream says them (:class:`flexiclip.ui.run_states.Watched`)."""

from __future__ import annotations

import threading
import time

from flexiclip.ui.run_states import CANCELLING, Watched
from flexiclip.ui.runs import Report, RunCancelled


def test_cancelling_is_said_in_the_runs_own_stream_before_its_end() -> None:
    cancel = threading.Event()
    stepped = threading.Event()

    def job(report: Report) -> str:
        for step in range(1, 10_000):
            report(f"running: step {step}", step / 10_000)
            stepped.set()
            if cancel.wait(0.02):  # the step under way when Cancel came takes a while yet
                time.sleep(0.3)
                raise RunCancelled(f"run_001 cancelled at step {step}")
        return "done"

    watched = Watched(job, cancel, poll=0.01)
    seen: list[str] = []
    for text, _ in watched.updates():
        seen.append(text)
        if stepped.is_set() and not cancel.is_set():
            cancel.set()  # the Cancel click: no answer of its own, the stream says it
    assert isinstance(watched.error, RunCancelled) and watched.result is None
    assert CANCELLING in seen and seen.index(CANCELLING) > 0
    assert seen[-1] == CANCELLING  # nothing but "cancelling" after it: the page's next line is "cancelled"
    assert all(not t.startswith("running") for t in seen[seen.index(CANCELLING):])
