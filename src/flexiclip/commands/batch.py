"""``flexiclip batch JOBS --out DIR``: many ``animate`` runs, locally or on Ray.

1. Read the jobs file and check every row against ``animate``'s parser; report
   each bad row with its line (exit 2 unless ``--skip-invalid``).
2. Leave out jobs an earlier batch finished; the rest are started, or resumed
   from their checkpoints.
3. Run them with the chosen executor; each result is recorded as it arrives
   (``DIR/summary.csv``, ``DIR/summary.json``), under a progress bar over jobs.
4. Print the final table; exit 0 when every job is done, 1 when some failed.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

HELP = "run many animate jobs from a CSV/JSONL/YAML file, locally or on a Ray cluster"

#: Test hook: ``1`` (every job) or comma-separated job names whose process exits
#: hard right after its first checkpoint, on the first attempt only.
CRASH_ONCE_ENV = "FLEXICLIP_BATCH_CRASH_ONCE"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``flexiclip batch``."""
    p.add_argument("jobs", type=Path, help="jobs file: .csv, .jsonl or .yaml; columns name, clipart and any "
                   "`flexiclip animate` option (prompt, guidance, motion, keyframes, frames, steps, seed, ...)")
    p.add_argument("--out", type=Path, required=True,
                   help="output folder: DIR/NAME run folder per job, DIR/summary.csv and summary.json")
    p.add_argument("--executor", default="local", choices=["local", "ray"],
                   help="local (default): this machine; ray: one Ray task per job")
    p.add_argument("--ray-address", default=None,
                   help="Ray cluster to use (e.g. auto, ray://HEAD:10001); default: start a local Ray")
    p.add_argument("--workers", type=int, default=None,
                   help="local: jobs at a time (default 1, in this process; N > 1: N worker processes); "
                        "ray without --ray-address: CPUs of the local Ray (default: all)")
    p.add_argument("--gpus-per-job", type=float, default=0.0, help="GPUs each Ray task asks for (default 0)")
    p.add_argument("--cpus-per-job", type=int, default=None,
                   help="CPU cores per job: its torch threads, and the CPUs a Ray task asks for "
                        "(default: animate's choice for one local job, else 1)")
    p.add_argument("--max-retries", type=int, default=1,
                   help="retries of a job whose worker process dies (default 1); the retry resumes it")
    p.add_argument("--skip-invalid", action="store_true", help="run the valid jobs even if some rows are invalid")
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"],
                   help="default device of jobs that do not set one")
    p.add_argument("--clip", default=None,
                   help="CLIP model (id, folder or 'tiny') for each job's CLIP column (default: none, left empty)")
    p.add_argument("--xclip", default=None,
                   help="X-CLIP model (id, folder or 'tiny') for each job's XCLIP column (default: none, left empty)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _check_options(args: argparse.Namespace) -> None:
    from flexiclip.errors import InputError

    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be at least 1, got {args.workers}")
    if args.cpus_per_job is not None and args.cpus_per_job < 1:
        raise InputError(f"--cpus-per-job must be at least 1, got {args.cpus_per_job}")
    if args.gpus_per_job < 0 or args.max_retries < 0:
        raise InputError("--gpus-per-job and --max-retries must be >= 0")
    if args.executor == "local" and (args.ray_address or args.gpus_per_job):
        raise InputError("--ray-address and --gpus-per-job are options of --executor ray")
    if args.ray_address and args.workers is not None:
        raise InputError("--workers sizes a local Ray; a Ray cluster at --ray-address has its own CPUs")
    if args.out.exists() and not args.out.is_dir():
        raise InputError(f"--out {args.out} is a file; give a folder")


def _crash_once_names() -> set[str] | None:
    value = os.environ.get(CRASH_ONCE_ENV, "").strip()
    if not value or value == "0":
        return set()
    return None if value in ("1", "all") else {v.strip() for v in value.split(",")}


def run(args: argparse.Namespace) -> int:
    """Run ``flexiclip batch``; returns the exit status.

    The job columns are derived from ``flexiclip animate``'s parser
    (:func:`flexiclip.commands.animate.add_arguments`).
    """
    from tqdm.auto import tqdm

    from flexiclip.batch.job_spec import JobSchema, validate_jobs
    from flexiclip.batch.jobs_file import read_jobs_file
    from flexiclip.batch.report import format_table, write_summary
    from flexiclip.batch.run_job import JobResult, finished_result
    from flexiclip.commands.animate import add_arguments as add_animate_arguments
    from flexiclip.errors import FlexiClipError, InputError

    _check_options(args)
    jobs_file, out = Path(args.jobs), Path(args.out)
    jobs, invalid = validate_jobs(read_jobs_file(jobs_file), JobSchema(add_animate_arguments), jobs_file, out,
                                  defaults={"device": args.device})
    for bad in invalid:
        print(f"flexiclip: error: {jobs_file.name} line {bad.line}: {bad.reason}", file=sys.stderr)
    if invalid and not args.skip_invalid:
        raise InputError(f"{len(invalid)} invalid job{'s' if len(invalid) > 1 else ''} in {jobs_file}; nothing "
                         "was run (fix them, or pass --skip-invalid to run the valid ones)")
    out.mkdir(parents=True, exist_ok=True)

    results: dict[int, JobResult] = {}  # by line, so the summary keeps the file's order
    for bad in invalid:
        results[bad.line] = JobResult(bad.name or f"line-{bad.line}", "failed",
                                      error=f"invalid job (line {bad.line}): {bad.reason}")
    to_run = []
    for job in jobs:
        try:
            earlier = finished_result(job, out)
        except FlexiClipError as exc:  # e.g. DIR/NAME is a link leading out of DIR
            earlier = JobResult(job.name, "failed", error=" ".join(str(exc).split()))
        if earlier is None:
            to_run.append(job)
        else:
            results[job.line] = earlier
    crash = _crash_once_names()
    for job in to_run:
        job.crash_once = crash is None or job.name in crash
        job.clip, job.xclip = args.clip, args.xclip
    line_of = {job.name: job.line for job in jobs}

    def ordered() -> list[JobResult]:
        return [results[k] for k in sorted(results)]

    threads = args.cpus_per_job or 0
    if args.executor == "ray":
        from flexiclip.batch.ray_executor import run_ray

        stream = run_ray(to_run, address=args.ray_address, num_cpus=args.workers, cpus_per_job=threads or 1,
                         gpus_per_job=args.gpus_per_job, threads=threads or 1, max_retries=args.max_retries)
    else:
        from flexiclip.batch.local_executor import run_local

        workers = args.workers or 1
        if workers > 1 and not threads:
            threads = max(1, (os.cpu_count() or 1) // workers)
        stream = run_local(to_run, workers=workers, threads=threads, max_retries=args.max_retries)

    bar = tqdm(total=len(jobs), initial=len(jobs) - len(to_run), desc="batch", unit="job",
               disable=args.no_progress, dynamic_ncols=True, file=sys.stderr)
    try:
        for result in stream:
            results[line_of[result.name]] = result
            write_summary(out, ordered(), jobs_file)
            if result.status != "done":
                bar.write(f"{result.name}: failed: {result.error}", file=sys.stderr)
            bar.update(1)
            bar.set_postfix(failed=sum(r.status != "done" for r in results.values()))
    finally:
        stream.close()  # an interrupted batch stops the workers it started
        bar.close()
        csv_path, json_path = write_summary(out, ordered(), jobs_file)
    final = ordered()
    print(format_table(final))
    print(f"wrote {csv_path} and {json_path}")
    return 0 if all(r.status == "done" for r in final) else 1
