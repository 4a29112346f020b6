"""Helpers shared by the benchmarks (no script here measures anything by itself).

``machine`` (what the numbers were measured on), ``stats`` (mean ± std per table cell),
``report`` (JSON printing and files), ``timing`` (wall-time medians, per-stage timer),
``compare`` (``--compare REF``: a git ref's library beside the tree's), ``harness``
(benchmark runs of ``animate``: methods, configs, targets, one row per run), ``tables``
(markdown tables of the metrics) and ``procedural_motion`` (target motions for any rig).
"""
