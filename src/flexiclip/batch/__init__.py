"""``flexiclip batch``: many animate jobs from a jobs file, on this machine or on Ray.

Layers, in order: :mod:`~flexiclip.batch.jobs_file` (CSV / JSONL / YAML rows with
line numbers) → :mod:`~flexiclip.batch.job_spec` (rows checked against
``flexiclip animate``'s parser) → :mod:`~flexiclip.batch.run_job` (one job into its
run folder, skip / resume) → :mod:`~flexiclip.batch.local_executor` and
:mod:`~flexiclip.batch.ray_executor` → :mod:`~flexiclip.batch.report` (summary
files, table). The command itself is :mod:`flexiclip.commands.batch`; each job runs
through :func:`flexiclip.api.animate`.
"""
