"""Running one job into its run folder, and the job's record ``batch_job.json``.

Each job's folder ``DIR/NAME`` is an ordinary ``flexiclip animate`` run folder,
plus ``batch_job.json`` (the job's options fingerprint, status, seconds, steps,
error and metrics), ``job.log`` (what the run printed) and ``metrics.json``
(as ``flexiclip metrics`` writes it). The record decides what a rerun does:

* ``done`` with the same fingerprint and a complete run → skipped;
* otherwise, with ``config.yaml`` and ``checkpoint.pt`` → resumed (``--resume``);
* with ``config.yaml`` but no checkpoint yet → started again (its partial files
  are removed; nothing of value is lost);
* a folder holding a run the batch did not make, or one made for other
  options, is never touched: the job fails and says so.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from flexiclip.batch.job_spec import Job
from flexiclip.errors import FlexiClipError
from flexiclip.io_utils import atomic_write_text, inside
from flexiclip.runs import layout

RECORD = "batch_job.json"
LOG = "job.log"
CRASH_MARK = ".crashed_once"  # test hook: see Job.crash_once


@dataclass
class JobResult:
    """Outcome of one job (a row of ``summary.csv``).

    Attributes
    ----------
    name : str
    status : str
        ``done`` or ``failed``.
    seconds : float
        Wall time of the run that finished (or failed) the job.
    steps : int
        Optimisation steps in the run folder's ``log.jsonl``.
    error : str
        One-line reason of a failure (empty when done).
    metrics : dict
        ``compute_run_metrics`` values (MV, TC, GD, DS, AE, VJ, CLIP, XCLIP; None
        where not computed: CLIP and XCLIP need the batch's ``--clip`` / ``--xclip``).
    skipped : bool
        Done by an earlier batch run and not rerun.
    """

    name: str
    status: str
    seconds: float = 0.0
    steps: int = 0
    error: str = ""
    metrics: dict[str, float | None] = field(default_factory=dict)
    skipped: bool = False


def one_line(exc: BaseException) -> str:
    """A one-line message for an exception (its type named unless it is a FlexiClipError)."""
    text = " ".join(str(exc).split())
    if isinstance(exc, FlexiClipError):
        return text
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def read_record(run: Path) -> dict[str, Any] | None:
    """The job record of a run folder, or None when absent or unreadable."""
    try:
        data = json.loads((run / RECORD).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    return data if isinstance(data, dict) else None


def _write_record(run: Path, job: Job, **fields: Any) -> None:
    record = {"name": job.name, "fingerprint": job.fingerprint, "line": job.line, "options": job.options,
              **fields}
    atomic_write_text(inside(run, RECORD), json.dumps(record, indent=2, allow_nan=False) + "\n")


def finished_result(job: Job, out_dir: Path) -> JobResult | None:
    """The recorded result when ``DIR/NAME`` already holds this job, finished; else None.

    Also returns a ``failed`` result (without touching the folder) when the folder
    holds a run that is not this job's, so that it is never overwritten.
    """
    run = inside(out_dir, job.name)
    record = read_record(run)
    if record is None:
        earlier = layout.run_marker(run)
        if earlier:
            return JobResult(job.name, "failed", error=f"{run} already holds a run ({earlier}) not made by "
                             "this batch; move it away or rename the job")
        return None
    if record.get("fingerprint") != job.fingerprint:
        return JobResult(job.name, "failed", error=f"{run} holds a run of other options (jobs file changed?); "
                         "delete it to redo the job, or give the job another name")
    if record.get("status") == "done" and layout.is_run_dir(run):
        result = JobResult(job.name, "done", seconds=float(record.get("seconds", 0.0)),
                           steps=int(record.get("steps", 0)), metrics=dict(record.get("metrics") or {}),
                           skipped=True)
        return result
    return None


def _steps_in_log(run: Path) -> int:
    try:
        lines = [ln for ln in (run / layout.LOG).read_text(encoding="utf-8").splitlines() if ln.strip()]
        return int(json.loads(lines[-1]).get("step", len(lines))) if lines else 0
    except (OSError, ValueError, AttributeError):
        return 0


def _exit_after_first_checkpoint(run: Path) -> None:
    """Test hook: kill this process the moment ``checkpoint.pt`` appears (first attempt only)."""
    mark = run / CRASH_MARK
    if mark.exists():
        return

    def watch() -> None:
        while not (run / layout.CHECKPOINT).exists():
            time.sleep(0.005)
        mark.touch()
        os._exit(70)

    threading.Thread(target=watch, daemon=True).start()


def run_job(job: Job, threads: int = 0) -> JobResult:
    """Run (or resume) one job in this process; never raises for a failing job.

    Parameters
    ----------
    job : Job
        The job; its run folder is ``job.args.out``.
    threads : int
        Torch CPU threads (0: ``animate``'s default).

    Returns
    -------
    JobResult
        ``done`` with steps and metrics, or ``failed`` with a one-line error.
    """
    import flexiclip.api as api
    from flexiclip.hardware import apply_threads
    from flexiclip.metrics.run_metrics import METRIC_KEYS
    from flexiclip.runs.staging import remove_run_outputs
    from flexiclip.train.config import RunConfig

    run = Path(job.args.out)
    run.mkdir(parents=True, exist_ok=True)
    record = read_record(run)
    ours = record is not None and record.get("fingerprint") == job.fingerprint
    resume = ours and (run / layout.CONFIG).is_file() and (run / layout.CHECKPOINT).is_file()
    if ours and not resume:  # an earlier attempt that never reached a checkpoint: start afresh
        remove_run_outputs(run, keep=())
    attempt = int(record.get("attempt", 0)) + 1 if ours else 1
    _write_record(run, job, status="running", attempt=attempt, pid=os.getpid(), host=socket.gethostname(),
                  resumed=resume)
    if job.crash_once:
        _exit_after_first_checkpoint(run)
    t0 = time.perf_counter()
    result = JobResult(job.name, "failed")
    try:
        with open(inside(run, LOG), "a", encoding="utf-8") as log, \
                contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
            print(f"--- attempt {attempt} ({'resumed' if resume else 'started'}) pid {os.getpid()}", flush=True)
            apply_threads(threads)
            if resume:
                cfg = api.resume_config(run, steps=job.args.steps, hq_scale=job.args.hq_scale)
            else:
                cfg = RunConfig.from_options(job.config_options)
            print(api.animate(cfg, resume=resume).summary(time.perf_counter() - t0))
            metrics = api.compute_metrics(run, clip=job.clip, xclip=job.xclip, device=job.args.device)
        result = JobResult(job.name, "done", metrics={k: metrics.get(k) for k in METRIC_KEYS})
    except Exception as exc:  # noqa: BLE001 - any failure of one job is recorded, the batch goes on
        result.error = one_line(exc)
    result.seconds = round(time.perf_counter() - t0, 3)
    result.steps = _steps_in_log(run)
    fields = {k: v for k, v in asdict(result).items() if k not in ("name", "skipped")}
    _write_record(run, job, attempt=attempt, pid=os.getpid(), host=socket.gethostname(),
                  resumed=resume, **fields)
    return result


def died_result(job: Job, attempts: int, how: str) -> JobResult:
    """The result of a job whose worker process died on every attempt."""
    tries = "attempt" if attempts == 1 else f"{attempts} attempts"
    return JobResult(job.name, "failed", steps=_steps_in_log(Path(job.args.out)),
                     error=f"the worker process died ({how}) on {tries}; rerun the batch to resume it")
