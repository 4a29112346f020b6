"""Speed benchmarks: each prints one JSON object (``python -m benchmarks.speed.NAME --help``)."""
