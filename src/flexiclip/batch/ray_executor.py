"""The Ray executor: one Ray task per job, on a local Ray or a Ray cluster.

* ``address=None`` starts a local Ray in this process (``num_cpus`` CPUs, no
  dashboard, a small object store: jobs pass only their options and a small
  result; the run folders are written straight to ``DIR``), and shuts it down
  at the end. An ``address`` (``auto``, ``ray://head:10001``, ``head:6379``)
  connects to a running cluster instead. A Ray session already initialised by
  the caller is used as it is and left running.
* Each task asks for ``num_cpus`` CPUs and ``num_gpus`` GPUs; Ray gives a GPU
  task its own ``CUDA_VISIBLE_DEVICES``, so ``--device auto`` picks it up.
* Results stream back with ``ray.wait`` as jobs finish.
* A worker that dies (killed, out of memory, node lost) is retried by Ray up to
  ``max_retries`` times; the retry resumes the job from its checkpoint. A job
  whose worker died on every attempt is recorded as failed.

On several nodes ``DIR`` (and the cliparts) must be on a filesystem every node
mounts at the same path, and flexiclip must be installed on every node.
"""

from __future__ import annotations

import logging
from collections.abc import Generator

from flexiclip.batch.job_spec import Job
from flexiclip.batch.run_job import JobResult, died_result, one_line, run_job
from flexiclip.errors import InputError

#: Object store of a local Ray: results are a few kB, so the minimum suffices.
LOCAL_OBJECT_STORE_BYTES = 100 * 1024 * 1024


def _import_ray():
    try:
        import ray
    except ImportError:
        raise InputError("--executor ray needs Ray: pip install 'flexiclip[ray]'") from None
    return ray


def _ray_task(job: Job, threads: int) -> JobResult:
    """Body of a Ray task (module level: workers import it by name)."""
    return run_job(job, threads)


def run_ray(jobs: list[Job], *, address: str | None = None, num_cpus: int | None = None,
            cpus_per_job: float = 1, gpus_per_job: float = 0, threads: int = 0,
            max_retries: int = 1) -> Generator[JobResult, None, None]:
    """Run ``jobs`` as Ray tasks, yielding each result as its job finishes.

    Parameters
    ----------
    jobs : list of Job
        Jobs to run (already validated; finished ones left out).
    address : str, optional
        Ray cluster address; None starts a local Ray.
    num_cpus : int, optional
        CPUs of the local Ray (None: all of this machine's).
    cpus_per_job, gpus_per_job : float
        Resources each task asks for.
    threads : int
        Torch CPU threads per job (0: ``animate``'s default).
    max_retries : int
        Retries of a task whose worker died.

    Yields
    ------
    JobResult
        In completion order.
    """
    if not jobs:
        return
    ray = _import_ray()
    started = False
    refs: dict = {}
    if not ray.is_initialized():
        try:
            if address:
                ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
            else:
                ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False,
                         object_store_memory=LOCAL_OBJECT_STORE_BYTES, logging_level=logging.WARNING)
        except Exception as exc:  # noqa: BLE001 - connection errors vary by Ray version
            where = f"the Ray cluster at {address}" if address else "a local Ray"
            raise InputError(f"cannot start {where}: {one_line(exc)}") from None
        started = True
    try:
        task = ray.remote(_ray_task)
        for job in jobs:
            ref = task.options(num_cpus=cpus_per_job, num_gpus=gpus_per_job, max_retries=max_retries,
                               retry_exceptions=False, name=f"flexiclip:{job.name}").remote(job, threads)
            refs[ref] = job
        while refs:
            ready, _ = ray.wait(list(refs), num_returns=1)
            for ref in ready:
                job = refs.pop(ref)
                try:
                    yield ray.get(ref)
                except ray.exceptions.RayError as exc:
                    if isinstance(exc, ray.exceptions.RayTaskError):
                        yield JobResult(job.name, "failed", error=one_line(exc.cause or exc))
                    else:
                        yield died_result(job, max_retries + 1, type(exc).__name__)
    finally:
        for ref in refs:  # interrupted: cancel what still runs (on a cluster, too)
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()
