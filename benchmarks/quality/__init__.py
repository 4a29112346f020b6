"""Quality benchmarks: metrics, errors and fidelity of runs and exports.

Each runs as ``python -m benchmarks.quality.NAME --help``.
"""
