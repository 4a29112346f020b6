"""Cliparts × methods under one guidance → metrics table (the paper's Tables 2 and 4).

For every clipart folder (AniClipart style: ``NAME/NAME_scaled.svg`` with its rig
beside it, prompts in ``prompts.json``) and every method

* ``flexiclip``   — Poisson deformer, temporal Jacobians, flow-matching loss (defaults),
* ``no-temporal`` — ``temporal.enabled = False`` (J_t = J^P_t; the flow loss needs the
  temporal module, so it is off too),
* ``no-flow``     — ``optim.use_flow = False`` (temporal module kept),
* ``arap``        — ``deformer = "arap"`` (AniClipart-style baseline: ARAP + bone loss),

one ``animate`` run is made under the chosen guidance:

* ``--guidance keyframes`` (default): a procedural motion per clipart
  (:mod:`benchmarks._lib.procedural_motion`; ``--motion sway`` for all, ``--motion auto``
  for a motion matching each prompt, or ``--motion NAME=MOTION,...,*=sway``);
* ``--guidance target --target-dir DIR``: ``DIR/NAME/`` (PNG frames) or
  ``DIR/NAME.gif|.mp4`` per clipart;
* ``--guidance sds --model ID``: the diffusion prior (passed through to RunConfig;
  needs real weights, untested on this machine).

Per run: MV, TC, GD, DS, AE (and CLIP / X-CLIP with ``--clip`` / ``--xclip``) from
``flexiclip.metrics.run_metrics.compute_run_metrics``, the mean absolute pixel error
(0–255, over all frames, pixels and RGB channels) of the exported frames to the
target video, and the wall time of ``animate``. Writes ``results.json`` and
``results.md`` into ``--out`` and prints the markdown.

Usage::

    python -m benchmarks.quality.evaluate [--cliparts ../shared/cliparts] [--names bat2 ...]
        [--methods flexiclip no-temporal no-flow arap] [--guidance keyframes]
        [--motion sway] [--size 128] [--frames 24] [--steps 200] [--seed 0]
        [--out runs/evaluate]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import torch

from benchmarks._lib.harness import (
    DEFAULT_CLIPARTS,
    METHODS,
    base_config,
    file_target,
    find_cliparts,
    find_target_file,
    keyframes_target,
    load_run_clipart,
    method_config,
    read_prompts,
    run_one,
    target_reference,
)
from benchmarks._lib.machine import machine_info
from benchmarks._lib.procedural_motion import MOTIONS, make_motion, write_keyframes
from benchmarks._lib.report import write_json
from benchmarks._lib.stats import finite_or_none, mean_std
from benchmarks._lib.tables import REFERENCE, fmt, markdown_table, metric_columns

#: ``--motion auto``: a procedural motion close to each sample clipart's prompt.
AUTO_MOTION = {"bat2": "wave", "dolphin2": "wave", "man_dance": "sway", "man_jump": "jump", "man_rap": "sway",
               "woman_wave": "sway"}


def parse_motion(spec: str, names: list[str]) -> dict[str, str]:
    """``sway`` | ``auto`` | ``NAME=MOTION,...[,*=MOTION]`` → {clipart: motion}."""
    if spec in MOTIONS:
        return {n: spec for n in names}
    if spec == "auto":
        return {n: AUTO_MOTION.get(n, "sway") for n in names}
    table: dict[str, str] = {}
    for item in spec.split(","):
        key, _, value = item.partition("=")
        if value not in MOTIONS:
            raise SystemExit(f"evaluate: bad --motion entry {item!r}; use MOTION, auto or NAME=MOTION with "
                             f"MOTION in {', '.join(MOTIONS)}")
        table[key.strip()] = value
    return {n: table.get(n, table.get("*", "sway")) for n in names}


def load_scorers(args: argparse.Namespace) -> tuple[Any, Any]:
    """CLIP / X-CLIP scorers when asked for (hub id or local folder)."""
    clip = xclip = None
    device = ("cuda" if torch.cuda.is_available() else "cpu") if args.device == "auto" else args.device
    if args.clip:
        from flexiclip.metrics.clip_identity import ClipIdentity

        clip = ClipIdentity.from_spec(args.clip, device)
    if args.xclip:
        from flexiclip.metrics.xclip_alignment import XClipAlignment

        xclip = XClipAlignment.from_spec(args.xclip, device)
    return clip, xclip


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cliparts", default=str(DEFAULT_CLIPARTS), help="folder of NAME/NAME_scaled.svg cliparts")
    p.add_argument("--names", nargs="*", default=None, help="only these cliparts (default: all)")
    p.add_argument("--methods", nargs="*", default=list(METHODS), choices=METHODS)
    p.add_argument("--guidance", default="keyframes", choices=("keyframes", "target", "sds"))
    p.add_argument("--motion", default="sway", help="sway|jump|wave|auto|NAME=MOTION,...,*=MOTION (keyframes)")
    p.add_argument("--target-dir", default=None, help="DIR/NAME/ frames or DIR/NAME.gif per clipart (target)")
    p.add_argument("--model", default=None, help="text-to-video hub id or folder (sds)")
    p.add_argument("--clip", default=None, help="CLIP model for the identity metric")
    p.add_argument("--xclip", default=None, help="X-CLIP model for the alignment metric")
    p.add_argument("--size", type=int, default=128)
    p.add_argument("--frames", type=int, default=24)
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--device", default="cpu", choices=("cpu", "cuda", "auto"), help="device of the runs")
    p.add_argument("--threads", type=int, default=1, help="torch threads (1 is fastest on the 2-core machine)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="RunConfig field for every run, e.g. optim.grad_clip=0 (repeatable)")
    p.add_argument("--out", default="runs/evaluate")
    args = p.parse_args(argv)
    if args.guidance == "target" and not args.target_dir:
        p.error("--guidance target needs --target-dir")
    if args.guidance == "sds" and not args.model:
        p.error("--guidance sds needs --model")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cliparts = find_cliparts(Path(args.cliparts), args.names)
    prompts = read_prompts(Path(args.cliparts))
    motions = parse_motion(args.motion, [n for n, _ in cliparts]) if args.guidance == "keyframes" else {}
    clip, xclip = load_scorers(args)
    machine = machine_info()  # at the start: the code that is imported now is the code measured
    rows: list[dict[str, Any]] = []
    start = time.perf_counter()
    for name, svg in cliparts:
        prompt = prompts.get(name, name.replace("_", " "))
        kw: dict[str, Any] = {}
        reference: dict[str, Any] | None = None
        if args.guidance == "keyframes":
            probe = base_config(svg, prompt, out, args.size, args.frames, args.steps, args.seed, "keyframes",
                                args.overrides, keyframes="unused")
            clipart, mesh = load_run_clipart(probe)
            poses = make_motion(motions[name], clipart.rig.keypoints, clipart.rig.edges, args.frames, args.size)
            kw["keyframes"] = str(write_keyframes(out / name / f"{motions[name]}_keyframes.json", poses, args.size,
                                                  f"procedural {motions[name]} of {name}"))
            probe.keyframes = kw["keyframes"]
            made = keyframes_target(probe, clipart, mesh)
            target = made["frames"]
            reference = target_reference(made, mesh)
        elif args.guidance == "target":
            kw["target"] = str(find_target_file(Path(args.target_dir), name))
            target = file_target(base_config(svg, prompt, out, args.size, args.frames, 0, 0, "target",
                                             args.overrides, **kw))
            from flexiclip.metrics.temporal_consistency import temporal_consistency

            reference = {"MV": None, "TC": temporal_consistency(target / 255.0), "GD": None, "DS": None,
                         "AE": None, "CLIP": None, "XCLIP": None, "err": 0.0, "static_err": None}
        else:
            kw["model"] = args.model
            target = None
        if reference is not None:
            rows.append({"clipart": name, "method": REFERENCE, "motion": motions.get(name), **reference,
                         "seconds": None})
        for method in args.methods:
            cfg = base_config(svg, prompt, out / name / method, args.size, args.frames, args.steps, args.seed,
                              args.guidance, args.overrides, device=args.device, **kw)
            method_config(cfg, method)
            row = {"clipart": name, "method": method, "motion": motions.get(name),
                   **run_one(cfg, target, clip, xclip)}
            rows.append(row)
            print(f"[{time.perf_counter() - start:7.1f}s] {name:<11} {method:<11} "
                  + " ".join(f"{k}={fmt(row[k])}" for k in ("MV", "TC", "GD", "DS", "AE", "err"))
                  + f" ({row['seconds']:.1f}s)", file=sys.stderr, flush=True)
    total = time.perf_counter() - start
    table = markdown_table(rows, args.methods)
    means = {m: {c: finite_or_none(mean_std([r[c] for r in rows if r["method"] == m and r.get(c) is not None])[0])
                  for c in metric_columns(rows) + ["seconds"]}
             for m in [REFERENCE, *args.methods]}
    doc = {"benchmark": "evaluate", "settings": dict(vars(args)), "machine": machine, "total_seconds": total,
           "means": means, "runs": rows}
    write_json(out / "results.json", doc)
    text = (f"Guidance `{args.guidance}`"
            + (f", motion `{args.motion}`" if args.guidance == "keyframes" else "")
            + f"; {args.size} px, {args.frames} frames, {args.steps} steps, seed {args.seed}; "
            + ("err = mean |frame − target| (0–255); " if args.guidance != "sds" else "")
            + f"total {total / 60:.1f} min.\n\n{table}\n")
    (out / "results.md").write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
