"""Quality benchmarks: metrics, errors and fidelity of runs and exports (``python -m benchmarks.quality.NAME --help``)."""
