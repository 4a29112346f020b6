"""``runs.forked``: a writer task in a forked child, its result and its errors back in the parent."""

from __future__ import annotations

import os
import signal
import sys
import threading

import numpy as np
import pytest

from flexiclip.errors import InputError
from flexiclip.runs import forked
from flexiclip.runs.forked import fork_is_safe, start_forked

needs_linux = pytest.mark.skipif(not (sys.platform.startswith("linux") and hasattr(os, "fork")),
                                 reason="forks only on Linux")


@pytest.fixture
def one_thread(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fork even where an earlier test left a thread behind (the children here touch nothing shared)."""
    monkeypatch.setattr(forked.threading, "active_count", lambda: 1)
    assert fork_is_safe()



@pytest.mark.usefixtures("one_thread")
@needs_linux
def test_the_task_runs_in_another_process_on_a_copy_of_this_ones_memory() -> None:
    parent = os.getpid()
    state = {"value": 1}

    def task() -> tuple[int, int]:
        state["value"] = 2  # changes the child's copy only
        return os.getpid(), state["value"]

    pid, value = start_forked(task).result()
    assert pid != parent and value == 2
    assert state["value"] == 1


@pytest.mark.usefixtures("one_thread")
@needs_linux
def test_a_large_result_comes_back_whole() -> None:
    """More than a pipe's buffer (64 KiB): the parent reads it all before waiting for the child."""
    frames = np.random.default_rng(0).integers(0, 256, (6, 64, 64, 4), dtype=np.uint8)
    got = start_forked(lambda: frames.copy()).result()
    np.testing.assert_array_equal(got, frames)


@pytest.mark.usefixtures("one_thread")
@needs_linux
def test_the_childs_error_is_raised_in_the_parent_with_its_type_and_message() -> None:
    def task() -> None:
        raise InputError("frame 3: cannot be rendered")

    pending = start_forked(task)
    with pytest.raises(InputError, match="frame 3: cannot be rendered"):
        pending.result()


@pytest.mark.usefixtures("one_thread")
@needs_linux
def test_an_error_that_does_not_pickle_still_comes_back_as_its_message() -> None:
    class Local(Exception):  # a local class does not pickle
        pass

    def task() -> None:
        raise Local("no pickle")

    with pytest.raises(RuntimeError, match="Local: no pickle"):
        start_forked(task).result()


@pytest.mark.usefixtures("one_thread")
@needs_linux
def test_a_child_killed_before_its_result_is_an_error_not_a_hang() -> None:
    def task() -> None:
        os.kill(os.getpid(), signal.SIGKILL)

    with pytest.raises(RuntimeError, match="without a result .signal 9"):
        start_forked(task).result()


def test_with_another_thread_alive_the_task_runs_in_a_thread_of_this_process() -> None:
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        assert not fork_is_safe()
        state = {"value": 1}

        def task() -> int:
            state["value"] = 2
            return os.getpid()

        assert start_forked(task).result() == os.getpid()
        assert state["value"] == 2  # the same memory: it ran here
    finally:
        stop.set()
        other.join()


def test_off_linux_nothing_forks(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(forked.sys, "platform", "darwin")
    assert not fork_is_safe()
    assert start_forked(os.getpid).result() == os.getpid()
