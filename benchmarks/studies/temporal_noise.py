"""Does the temporal module remove temporal noise? A controlled test (prints markdown, writes JSON).

The paper claims the temporal Jacobians and the flow-matching loss remove temporal
noise (jitter) from the animation. Here the noise is put in on purpose: a clean,
smooth base motion (``sway`` by default, :mod:`benchmarks._lib.procedural_motion`) gets
independent per-frame Gaussian offsets on every keypoint (std ``σ`` px per
coordinate, frame 0 untouched), the jittered poses are ARAP-deformed and rendered
into a target video, and every method is fitted to it with ``guidance="target"``:

* ``flexiclip``, ``no-temporal``, ``no-flow``, ``arap`` (as in :mod:`benchmarks.quality.evaluate`).

For each run: DS, TC, GD (``compute_run_metrics``), the mean absolute pixel error
(0–255) to the CLEAN target video (``err clean``: how much of the noise was
removed) and to the noisy target it was fitted to (``err noisy``), and the vertex
jitter ``VJ`` = mean over frames t = 1..N−2 and vertices of the second difference
‖V_{t+1} − 2V_t + V_{t−1}‖ (px/frame²; smooth motion has a small VJ, per-frame
noise a large one; DS, a mean step length, mixes motion and noise). Each seed
draws a new jitter and seeds the run. Reported: mean ± std over seeds (and
cliparts) per noise level and method, and the same numbers of the target itself.

Usage::

    python -m benchmarks.studies.temporal_noise [--names man_jump] [--motion sway]
        [--sigmas 0 1 2 4] [--seeds 0 1 2] [--size 96] [--steps 120] [--out runs/temporal_noise]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks._lib.harness import (
    DEFAULT_CLIPARTS,
    METHODS,
    base_config,
    find_cliparts,
    load_run_clipart,
    method_config,
    pixel_error,
    read_prompts,
    run_one,
)
from benchmarks._lib.machine import machine_info
from benchmarks._lib.procedural_motion import MOTIONS, add_jitter, make_motion, render_poses, write_png_folder
from benchmarks._lib.report import write_json
from benchmarks._lib.stats import group_stats
from benchmarks._lib.tables import fmt

TARGET = "target"
"""Row name of the (noisy) target's own numbers."""

COLUMNS = ("DS", "TC", "GD", "VJ", "err_clean", "err_noisy")
HEAD = {"DS": "DS ↓", "TC": "TC ↓", "GD": "GD ↓", "VJ": "VJ ↓", "err_clean": "err clean ↓",
        "err_noisy": "err noisy"}


def vertex_jitter(vertices: np.ndarray) -> float:
    """Mean second-difference length of ``(N, V, 2)`` vertices, px/frame² (0 for N < 3)."""
    v = np.asarray(vertices, dtype=np.float64)
    if v.shape[0] < 3:
        return 0.0
    return float(np.linalg.norm(v[2:] - 2.0 * v[1:-1] + v[:-2], axis=-1).mean())


def target_row(poses: np.ndarray, clean: np.ndarray, noisy: np.ndarray, mesh: Any) -> dict[str, Any]:
    """DS, TC, GD, VJ and errors of a target video made from ``poses``."""
    from flexiclip.deform.arap import ARAPDeformer
    from flexiclip.metrics.deformation_smoothness import deformation_smoothness
    from flexiclip.metrics.geometric_deviation import geometric_deviation
    from flexiclip.metrics.temporal_consistency import temporal_consistency

    with torch.no_grad():
        verts = ARAPDeformer(mesh)(torch.as_tensor(poses, dtype=torch.float32)).numpy().astype(np.float64)
    return {"DS": deformation_smoothness(poses), "TC": temporal_consistency(noisy),
            "GD": geometric_deviation(verts, mesh.vertices, mesh.faces), "VJ": vertex_jitter(verts),
            "err_clean": float(np.abs(noisy.astype(np.float64) - clean.astype(np.float64)).mean()),
            "err_noisy": 0.0}


def summarise(rows: list[dict[str, Any]], sigmas: list[float], methods: list[str]) -> list[dict[str, Any]]:
    """Mean ± std over seeds and cliparts per (σ, method), the target first."""
    out = []
    for sigma in sigmas:
        for method in [TARGET, *methods]:
            mine = [r for r in rows if r["sigma"] == sigma and r["method"] == method]
            if not mine:
                continue
            out.append({"sigma": sigma, "method": method, **group_stats(mine, COLUMNS)})
    return out


def markdown(summary: list[dict[str, Any]]) -> str:
    """``σ | method | DS ↓ | …`` with ``mean ± std`` cells."""
    lines = ["| σ px | method | " + " | ".join(HEAD[c] for c in COLUMNS) + " | runs |",
             "|---" * (len(COLUMNS) + 3) + "|"]
    for e in summary:
        cells = [f"{fmt(e[c][0])} ± {fmt(e[c][1])}" for c in COLUMNS]
        name = f"*{TARGET}*" if e["method"] == TARGET else e["method"]
        lines.append(f"| {e['sigma']:g} | {name} | " + " | ".join(cells) + f" | {e['n']} |")
    return "\n".join(lines)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cliparts", default=str(DEFAULT_CLIPARTS))
    p.add_argument("--names", nargs="*", default=["man_jump"], help="cliparts (1–2 keep it short)")
    p.add_argument("--methods", nargs="*", default=list(METHODS), choices=METHODS)
    p.add_argument("--motion", default="sway", choices=MOTIONS, help="the clean base motion")
    p.add_argument("--sigmas", nargs="*", type=float, default=[0.0, 1.0, 2.0, 4.0],
                   help="jitter std per coordinate, px of the run's canvas")
    p.add_argument("--seeds", nargs="*", type=int, default=[0, 1, 2])
    p.add_argument("--size", type=int, default=96)
    p.add_argument("--frames", type=int, default=24)
    p.add_argument("--steps", type=int, default=120)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="RunConfig field for every run, e.g. optim.grad_clip=0 (repeatable)")
    p.add_argument("--out", default="runs/temporal_noise")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    from flexiclip.runs.read import read_meshes

    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cliparts = find_cliparts(Path(args.cliparts), args.names)
    prompts = read_prompts(Path(args.cliparts))
    machine = machine_info()  # at the start: the code that is imported now is the code measured
    rows: list[dict[str, Any]] = []
    start = time.perf_counter()
    for name, svg in cliparts:
        prompt = prompts.get(name, name.replace("_", " "))
        probe = base_config(svg, prompt, out, args.size, args.frames, args.steps, 0, "target", args.overrides,
                            target="unused")
        clipart, mesh = load_run_clipart(probe)
        base = make_motion(args.motion, clipart.rig.keypoints, clipart.rig.edges, args.frames, args.size)
        clean = render_poses(clipart, mesh, base, args.size, probe.export_supersample)
        for sigma in args.sigmas:
            for seed in args.seeds:
                poses = add_jitter(base, sigma, seed)
                noisy = render_poses(clipart, mesh, poses, args.size, probe.export_supersample)
                tag = f"sigma{sigma:g}_seed{seed}"
                folder = write_png_folder(noisy, out / name / "targets" / tag)
                common = {"clipart": name, "sigma": sigma, "seed": seed}
                rows.append({**common, "method": TARGET, **target_row(poses, clean, noisy, mesh), "seconds": None})
                for method in args.methods:
                    cfg = base_config(svg, prompt, out / name / tag / method, args.size, args.frames, args.steps,
                                      seed, "target", args.overrides, target=str(folder), device="cpu")
                    method_config(cfg, method)
                    row = run_one(cfg, noisy.astype(np.float64))
                    row["VJ"] = vertex_jitter(read_meshes(Path(cfg.out))[0])
                    row["err_noisy"] = row.pop("err")
                    row["err_clean"] = pixel_error(Path(cfg.out), clean.astype(np.float64))
                    rows.append({**common, "method": method, **row})
                    print(f"[{time.perf_counter() - start:7.1f}s] {name} σ={sigma:g} seed={seed} {method:<11} "
                          + " ".join(f"{c}={fmt(row[c])}" for c in COLUMNS) + f" ({row['seconds']:.1f}s)",
                          file=sys.stderr, flush=True)
    total = time.perf_counter() - start
    summary = summarise(rows, args.sigmas, args.methods)
    table = markdown(summary)
    doc = {"benchmark": "temporal_noise", "settings": vars(args), "machine": machine,
           "total_seconds": total, "summary": summary, "runs": rows}
    write_json(out / "results.json", doc)
    text = (f"Target guidance on `{args.motion}` + per-frame keypoint jitter σ (px at {args.size} px) on "
            f"{', '.join(n for n, _ in cliparts)}; {args.frames} frames, {args.steps} steps, seeds "
            f"{' '.join(map(str, args.seeds))}; mean ± std over seeds; total {total / 60:.1f} min.\n\n{table}\n")
    (out / "results.md").write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
