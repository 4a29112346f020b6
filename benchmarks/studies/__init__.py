"""Controlled studies of the temporal module (``python -m benchmarks.studies.NAME --help``)."""
