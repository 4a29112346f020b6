"""The local executor: jobs one after another in this process, or N at a time in
separate processes.

With ``workers == 1`` each job runs here, in-process (no start-up cost). With
``workers > 1`` each job attempt is its own process, so a job that crashes its
interpreter (segfault, out-of-memory kill) takes only itself down: it is retried
up to ``max_retries`` times, resuming from its checkpoint, and then recorded as
failed while the other jobs go on. The processes come from a ``forkserver``
that imported torch and flexiclip once (``spawn`` where there is no forkserver):
an attempt starts in well under a second instead of re-importing torch, and no
process is forked from this one, whose torch may already run threads.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
from collections import deque
from collections.abc import Iterator
from multiprocessing.connection import wait
from pathlib import Path

from flexiclip.batch.job_spec import Job
from flexiclip.batch.run_job import JobResult, died_result, read_record, run_job


#: Imported once by the forkserver, so that each job process starts warm.
PRELOAD = ["flexiclip.batch.run_job", "flexiclip.api", "flexiclip.train.animate",
           "flexiclip.metrics.run_metrics"]


def _context() -> mp.context.BaseContext:
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(PRELOAD)
        return ctx
    return mp.get_context("spawn")


def _process_main(job: Job, threads: int) -> None:
    """Entry point of a worker process (module level, so ``spawn`` can pickle it)."""
    run_job(job, threads)


def _how(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            return f"killed by {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"killed by signal {-exitcode}"
    return f"exit status {exitcode}"


def _recorded(job: Job) -> JobResult | None:
    """The result a worker process wrote in the job's record, if it finished the job."""
    record = read_record(Path(job.args.out))
    if not record or record.get("fingerprint") != job.fingerprint or record.get("status") not in ("done", "failed"):
        return None
    return JobResult(job.name, record["status"], seconds=float(record.get("seconds", 0.0)),
                     steps=int(record.get("steps", 0)), error=str(record.get("error", "")),
                     metrics=dict(record.get("metrics") or {}))


def run_local(jobs: list[Job], *, workers: int = 1, threads: int = 0, max_retries: int = 1) -> Iterator[JobResult]:
    """Run ``jobs`` on this machine, yielding each result as its job finishes.

    Parameters
    ----------
    jobs : list of Job
        Jobs to run (already validated; finished ones left out).
    workers : int
        1: one after another in this process; N > 1: N worker processes at a time.
    threads : int
        Torch CPU threads per job (0: ``animate``'s default).
    max_retries : int
        Extra attempts for a job whose worker process dies (``workers > 1``).

    Yields
    ------
    JobResult
        In completion order.
    """
    if workers <= 1:
        for job in jobs:
            yield run_job(job, threads)
        return
    ctx = _context()
    pending: deque[tuple[Job, int]] = deque((job, 1) for job in jobs)
    running: dict[int, tuple[mp.process.BaseProcess, Job, int]] = {}
    try:
        while pending or running:
            while pending and len(running) < workers:
                job, attempt = pending.popleft()
                proc = ctx.Process(target=_process_main, args=(job, threads), name=f"flexiclip-batch:{job.name}")
                proc.start()
                running[proc.sentinel] = (proc, job, attempt)
            for sentinel in wait(list(running)):
                proc, job, attempt = running.pop(sentinel)  # type: ignore[index]
                proc.join()
                result = _recorded(job) if proc.exitcode == 0 else None
                if result is not None:
                    yield result
                elif attempt <= max_retries:
                    pending.appendleft((job, attempt + 1))
                else:
                    yield died_result(job, attempt, _how(proc.exitcode))
    finally:
        for proc, _, _ in running.values():  # interrupted: stop the workers we started
            proc.terminate()
            proc.join()
