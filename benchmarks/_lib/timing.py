"""Wall-time helpers of the speed benchmarks, and a per-stage timer of a training step."""

from __future__ import annotations

import resource
import statistics
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any


def wall_times(fn: Callable[[], Any], repeats: int, warmup: int = 1) -> list[float]:
    """Seconds of each of ``repeats`` calls of ``fn()``, after ``warmup`` calls that are not timed."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return times


def median_ms(fn: Callable[[], Any], repeats: int = 5, warmup: int = 1) -> float:
    """Median wall time of ``fn()`` in milliseconds (3 decimals)."""
    return round(1e3 * statistics.median(wall_times(fn, repeats, warmup)), 3)


def first_and_median_ms(fn: Callable[[], Any], repeats: int, warmup: int) -> tuple[float, float]:
    """(first call, median of ``repeats`` calls after ``warmup`` more) in milliseconds (1 decimal)."""
    start = time.perf_counter()
    fn()
    first = time.perf_counter() - start
    return round(1e3 * first, 1), round(1e3 * statistics.median(wall_times(fn, repeats, warmup)), 1)


def median_and_min_s(fn: Callable[[], Any], repeats: int) -> dict[str, float]:
    """``{"median", "min"}`` seconds (4 decimals) of ``repeats`` calls after one warm-up call."""
    times = wall_times(fn, repeats, 1)
    return {"median": round(statistics.median(times), 4), "min": round(min(times), 4)}


def peak_rss_gb() -> float:
    """Peak resident set size of this process so far (GB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6


class StageTimer:
    """Seconds and peak memory per stage of a step, by wrapping the components' methods.

    ``motion`` (the posing chain), ``render`` (every renderer call), ``encode`` (VAE
    encodes, video SDS only), ``unet`` (noise predictions) and ``backward``.
    Peak memory is the process's peak RSS after the stage on the CPU (it only
    grows) and the peak allocated GPU memory during the stage on CUDA.
    """

    def __init__(self, device: Any) -> None:
        self.device = device
        self.seconds: dict[str, float] = {}
        self.peak_gb: dict[str, float] = {}

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        import torch

        cuda = self.device.type == "cuda"
        if cuda:
            torch.cuda.synchronize()
            torch.cuda.reset_peak_memory_stats()
        t0 = time.perf_counter()
        try:
            yield
        finally:
            if cuda:
                torch.cuda.synchronize()
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0
            peak = torch.cuda.max_memory_allocated() / 1e9 if cuda else peak_rss_gb()
            self.peak_gb[name] = max(self.peak_gb.get(name, 0.0), peak)

    def wrap(self, obj: Any, attr: str, name: str) -> None:
        fn: Callable[..., Any] = getattr(obj, attr)

        def timed(*args: Any, **kwargs: Any) -> Any:
            with self.stage(name):
                return fn(*args, **kwargs)

        setattr(obj, attr, timed)


def staged_step(trainer: Any, timer: StageTimer) -> None:
    """One training step of a ``Trainer`` with the backward timed as its own stage."""
    losses = trainer.losses()
    trainer.optimizer.zero_grad(set_to_none=True)
    with timer.stage("backward"):
        losses["total"].backward()
    trainer.optimizer.step()
