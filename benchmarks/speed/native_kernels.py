"""What each C kernel saves in a whole step, measured in pairs (prints JSON).

One trainer (``step.py``'s target row: Pip, the cheering key poses, 24 frames, 256²,
``--train-size 0``, the old mesh density) runs steps in pairs: one with the chosen
kernels' torch code, one with the C kernels, in alternating order. A pair's two steps
run seconds apart, so a change of the machine's speed (this VM's swings by 1.5x within
minutes) hits both; the median of the pairs' differences is the saving. Each kernel is
switched through its function's ``backend`` argument, patched where the renderer and
the temporal module call it.

Usage (from the repository root)::

    python -m benchmarks.speed.native_kernels [--pairs 10] [--threads 1]
        [--kernels rasterize,overlap,cells,shade,maps,composite,box,residual,attention,euler]
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any
from unittest import mock

import torch

from benchmarks._lib.machine import machine_info
from benchmarks._lib.report import print_json
from benchmarks.speed.step import base_config
from flexiclip.guidance import cell_pyramid, target
from flexiclip.motion import banded_mixing, euler_integration, temporal_correction
from flexiclip.render import cell_frames, composite, face_affine, mesh_renderer, rasterize, span_shading
from flexiclip.train.components import build_components
from flexiclip.train.trainer import Trainer

#: kernel name → the (module whose global is patched, global name, function with ``backend``) it covers
KERNELS: dict[str, list[tuple[Any, str, Callable[..., Any]]]] = {
    "rasterize": [(mesh_renderer, "rasterize_triangles", rasterize.rasterize_triangles)],
    "overlap": [(mesh_renderer, "overlapping_samples", rasterize.overlapping_samples)],
    "cells": [(mesh_renderer, name, getattr(cell_frames, name))
              for name in ("sample_cells", "cell_slots", "sample_slots")],
    "shade": [(mesh_renderer, "shade_spans", span_shading.shade_spans)],
    "maps": [(mesh_renderer, "face_affine", face_affine.face_affine)],
    "composite": [(mesh_renderer, "composite_over", composite.composite_over)],
    "box": [(cell_pyramid, "box_average", cell_pyramid.box_average)],
    "residual": [(target, "cell_pyramid_sums", cell_pyramid.cell_pyramid_sums)],
    "attention": [(temporal_correction, "banded_mix", banded_mixing.banded_mix)],
    "euler": [(temporal_correction, "euler_integrate", euler_integration.euler_integrate)],
}


def paired_steps(kernels: list[str], pairs: int, frames: int, size: int) -> dict:
    """CPU seconds of ``pairs`` torch steps and ``pairs`` C-kernel steps, alternating."""
    cfg = base_config(frames, size, "cpu", 0, True)
    comps = build_components(cfg)
    backend = {"value": "auto"}

    def switched(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
        return fn(*args, backend=backend["value"], **kwargs)

    patches = [mock.patch.object(module, name, functools.partial(switched, fn))
               for k in kernels for module, name, fn in KERNELS[k]]
    seconds: dict[str, list[float]] = {"torch": [], "auto": []}
    with tempfile.TemporaryDirectory() as tmp, contextlib.ExitStack() as stack:
        for patch in patches:
            stack.enter_context(patch)
        trainer = Trainer(cfg, comps, Path(tmp))
        trainer.train_step()  # warm-up: builds the kernels, factorises the solves
        for i in range(pairs):
            for value in ("torch", "auto") if i % 2 else ("auto", "torch"):
                backend["value"] = value
                start = time.process_time()
                trainer.train_step()
                seconds[value].append(time.process_time() - start)
    saved = [a - b for a, b in zip(seconds["torch"], seconds["auto"])]
    return {"kernels": kernels, "pairs": pairs, "faces": comps.mesh.num_faces,
            "torch_cpu_seconds_per_step": statistics.median(seconds["torch"]),
            "native_cpu_seconds_per_step": statistics.median(seconds["auto"]),
            "saved_cpu_seconds_per_step": statistics.median(saved),
            "torch_runs": seconds["torch"], "native_runs": seconds["auto"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kernels", default=",".join(KERNELS), help=f"comma-separated, of {', '.join(KERNELS)}")
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--frames", type=int, default=24)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    kernels = [k for k in args.kernels.split(",") if k]
    unknown = sorted(set(kernels) - set(KERNELS))
    if unknown:
        ap.error(f"unknown kernels {unknown}; choose from {sorted(KERNELS)}")
    torch.set_num_threads(args.threads)
    rows = [paired_steps([k], args.pairs, args.frames, args.size) for k in kernels]
    if len(kernels) > 1:
        rows.append(paired_steps(kernels, args.pairs, args.frames, args.size))
    print_json({"machine": machine_info(), "threads": args.threads, "rows": rows})


if __name__ == "__main__":
    main()
