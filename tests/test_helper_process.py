"""The helper process: jobs run beside the caller, their answers, logs, warnings and errors come back."""

from __future__ import annotations

import logging
import os
import sys
import time
import warnings

import pytest

from flexiclip.errors import InputError
from flexiclip.helper_process import ENV, HelperLost, HelperProcess
from tests._support import helper_jobs as jobs

pytestmark = pytest.mark.skipif(not hasattr(os, "fork") or (os.cpu_count() or 1) < 2,
                                reason="the helper forks, on a machine of two cores or more")


@pytest.fixture
def helper(monkeypatch):
    monkeypatch.delenv(ENV, raising=False)
    h = HelperProcess.fork()
    assert h is not None
    yield h
    h.close()


def test_jobs_run_in_another_process_in_order(helper) -> None:
    first = helper.submit(jobs.add, 2, b=3)
    second = helper.submit(jobs.pid)  # the first answer is received before the second job goes
    assert first.done and first.result() == 5
    assert second.result() == helper.pid != os.getpid()


def test_errors_come_back_as_raised(helper) -> None:
    with pytest.raises(InputError, match="^bad clipart: x.svg$"):
        helper.submit(jobs.fail_input, "bad clipart: x.svg").result()
    with pytest.raises(ZeroDivisionError) as bug:
        helper.submit(jobs.fail_bug).result()
    if sys.version_info >= (3, 11):  # where it happened, for a bug
        assert any("in the helper process" in note and "fail_bug" in note for note in bug.value.__notes__)
    with pytest.raises(RuntimeError, match="could not send its result back"):
        helper.submit(jobs.unpicklable_result).result()
    assert helper.submit(jobs.add, 1).result() == 1  # the helper lives on


def test_log_records_and_warnings_are_the_callers(helper, caplog) -> None:
    job = helper.submit(jobs.talk, "here")
    with caplog.at_level(logging.WARNING, logger="flexiclip.test_helper"):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            assert job.result() == "here"
    assert [r.getMessage() for r in caplog.records if r.name == "flexiclip.test_helper"] == ["warned here"]
    assert [str(w.message) for w in caught] == ["careful: here"] and caught[0].category is UserWarning


def test_a_lost_helper_says_so(helper) -> None:
    with pytest.raises(HelperLost):
        helper.submit(jobs.die).result()
    with pytest.raises(HelperLost):
        helper.submit(jobs.add, 1)


def test_close_cuts_a_running_job_short(helper) -> None:
    helper.submit(jobs.sleep, 30.0)
    t0 = time.monotonic()
    helper.close()
    assert time.monotonic() - t0 < 10.0
    with pytest.raises(HelperLost):
        helper.submit(jobs.add, 1)
    helper.close()  # twice is fine


def test_a_write_cut_short_leaves_no_temporary_file(helper, tmp_path) -> None:
    started = tmp_path / "started"
    helper.submit(jobs.slow_write, str(tmp_path / "out.png"), str(started))
    deadline = time.monotonic() + 30
    while not started.exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert len(list(tmp_path.glob(".out.tmp-*"))) == 1
    t0 = time.monotonic()
    helper.close()
    assert time.monotonic() - t0 < 5.0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["started"]


def test_turned_off_by_the_environment(monkeypatch) -> None:
    monkeypatch.setenv(ENV, "0")
    assert HelperProcess.fork() is None
