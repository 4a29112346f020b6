"""Can the temporal module change shape where keypoints cannot? A controlled study (JSON rows + markdown).

The temporal Jacobians ``J^R`` are FlexiClip's only part that can deform a drawing
*between* keypoints over time. Here the targets are built so that keypoint motion
alone cannot explain them: the rest mesh's vertices are moved directly by a
non-rigid field, the keypoints only moving as the field moves them (or not at
all), the result is drawn with the project's renderer and fitted with
``guidance="target"``:

``squash`` (man_jump, AniClipart rig)
    a jump (parabola of ``height`` px at 256 px between u = 0.1 and 0.7, the
    schedule of ``benchmarks._lib.procedural_motion.jump``) whose whole body stretches
    vertically while airborne (``1 + stretch·sin²(2π·air)``: fast rising and
    falling, none at the apex) and squashes on landing (``1 − squash·sin(π·land)``,
    u ∈ [0.7, 0.95]), both about the ground point, with the width scaled by the
    inverse (area kept). 12 % stretch, 15 % squash, 24 px.
``breathe`` (octopus example)
    the head (mantle) swells and shrinks twice: ``v ← c + (v − c)(1 + a(u) w(v))``
    about the midpoint ``c`` of head keypoints 0 and 1, ``w = exp(−‖v − c‖²/2r²)``
    with ``r = ‖k0 − k1‖``, ``a(u) = 0.15 sin²(2πu)``. Only two keypoints are in the
    head, and they move along the head's axis only.
``curl`` (dog example)
    the tail bends sideways between its two keypoints (hip 4, tip 5), which stay
    exactly where they are: ``v ← v + n̂·A sin(2πu)·sin(π s)·exp(−h²/2(0.35L)²)``,
    ``s``/``h`` the position along/across the hip→tip segment of length ``L``,
    ``A = 0.35 L``. No keypoint moves at all.

The fields are in :mod:`benchmarks.studies.nonrigid_motion`. Why these cliparts: each has a part that is a large area with few keypoints (man_jump's
whole figure for a global squash, the octopus's head with two keypoints, the dog's tail
with one keypoint at each end), so the target's shape change is far from every
keypoint; man_jump is the AniClipart rig with the matching prompt, and the two
examples ship with the package (no ``../shared`` needed for them).

Methods (:mod:`benchmarks.quality.evaluate`): ``flexiclip`` (defaults), ``no-temporal``,
``no-flow``, ``arap``, plus any ``--variant LABEL:KEY=VALUE,...`` (``flexiclip`` with
RunConfig overrides, for tuning). All share ``--segments`` Bézier segments so that the
keypoints can follow the target's keypoint motion (the rest is shape), and all run every
``--steps`` step (early stopping off: ``optim.plateau_patience=0``).

Per run: ``err`` = mean |exported frame − target| (0–255, all frames, pixels and RGB
channels); ``GD`` and ``VJ`` from ``compute_run_metrics``; ``dV_R`` = mean ‖V_t − V^P_t‖
over frames and vertices (px at the run's canvas), how far the temporal module moved
the mesh away from its spatial posing (0 without it). Reference rows per target:
``target`` (its own GD and VJ), ``keypoints-only`` (ARAP posing to the target's exact
keypoints: the best a keypoint-only explanation does) and ``static`` (the rest pose).
Mean ± sample std over seeds.

Usage::

    python -m benchmarks.studies.temporal_study [--targets squash breathe curl] [--seeds 0 1 2]
        [--size 96] [--frames 16] [--steps 150] [--segments 3]
        [--variant lrT1e-2:optim.lr_temporal=0.01] [--out runs/temporal_study]

``--demo`` instead runs the keyframes demo (``flexiclip demo``: Pip, 256 px, 24 frames, 150
steps) once per method on the first seed: ``err`` to its ARAP keyframes target, key-pose
error, flipped triangles, GD, VJ, ``dV_R`` (to check that a tuned setting does not hurt it).

Finished runs are kept in ``OUT/rows.jsonl`` and skipped when the study is rerun with
the same settings (``--fresh`` starts again).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks._lib.harness import (
    DEFAULT_CLIPARTS,
    METHODS,
    apply_overrides,
    base_config,
    keyframes_target,
    load_run_clipart,
    method_config,
    run_one,
)
from benchmarks._lib.machine import machine_info
from benchmarks._lib.paths import EXAMPLES as BUNDLED
from benchmarks._lib.procedural_motion import render_poses, render_vertices, write_png_folder
from benchmarks._lib.report import json_row, write_json
from benchmarks._lib.stats import group_stats
from benchmarks._lib.tables import fmt
from benchmarks.studies.nonrigid_motion import bend_between, breathe, squash_stretch

EXAMPLES = BUNDLED / "cliparts"

REFERENCES = ("target", "keypoints-only", "static")
"""Reference rows of every target (not methods)."""

FIXED = ("optim.plateau_patience=0",)
"""Overrides of every run (before ``--set``): no early stop, so every method gets all ``--steps``."""

COLUMNS = ("err", "GD", "VJ", "dV_R")
HEAD = {"err": "err ↓", "GD": "GD", "VJ": "VJ", "dV_R": "dV_R px"}


@dataclass(frozen=True)
class Target:
    """One target of the study: a clipart, a prompt and a field of the rest vertices."""

    clipart: Path
    prompt: str
    field: Callable[[np.ndarray, np.ndarray, int, int], np.ndarray]
    """``(rest vertices (V, 2), rest keypoints (M, 2), frames, size) → (N, V, 2)``."""


TARGETS: dict[str, Target] = {
    "squash": Target(DEFAULT_CLIPARTS / "man_jump" / "man_jump_scaled.svg", "a man jumping",
                     lambda v, k, n, size: squash_stretch(v, n, size)),
    "breathe": Target(EXAMPLES / "octopus.svg", "an octopus breathing",
                      lambda v, k, n, size: breathe(v, n, 0.5 * (k[0] + k[1]), float(np.linalg.norm(k[0] - k[1])))),
    "curl": Target(EXAMPLES / "dog.svg", "a dog wagging its tail",
                   lambda v, k, n, size: bend_between(v, n, k[4], k[5])),
}


# --------------------------------------------------------------------- measuring
def target_video(name: str, cfg: Any) -> dict[str, Any]:
    """Build target ``name`` on the run's own rest mesh and render it like the exported frames.

    Returns
    -------
    dict
        ``frames`` ``(N, H, W, 3)`` uint8, ``vertices`` ``(N, V, 2)``, ``keypoints``
        ``(N, M, 2)`` (the target's keypoint vertices), ``mesh`` and the references'
        ``kp_frames`` (ARAP to the target keypoints), ``kp_vertices`` and ``static``.
    """
    import torch

    from flexiclip.deform.arap import ARAPDeformer

    clipart, mesh = load_run_clipart(cfg)
    rest, keys = mesh.vertices, np.asarray(clipart.rig.keypoints, dtype=np.float64)
    verts = TARGETS[name].field(rest, keys, cfg.frames, cfg.size)
    keypoints = verts[:, mesh.keypoint_ids]
    frames = render_vertices(clipart, mesh, verts, cfg.size, cfg.export_supersample)
    with torch.no_grad():
        kp_verts = ARAPDeformer(mesh)(torch.as_tensor(keypoints, dtype=torch.float32)).numpy().astype(np.float64)
    kp_frames = render_poses(clipart, mesh, keypoints, cfg.size, cfg.export_supersample)
    static = render_vertices(clipart, mesh, np.repeat(rest[None], cfg.frames, 0), cfg.size, cfg.export_supersample)
    return {"frames": frames, "vertices": verts, "keypoints": keypoints, "mesh": mesh, "kp_frames": kp_frames,
            "kp_vertices": kp_verts, "static": static}


def reference_rows(target: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """``target``, ``keypoints-only`` and ``static`` rows (err, GD, VJ; dV_R is 0)."""
    from flexiclip.metrics.geometric_deviation import geometric_deviation
    from flexiclip.metrics.vertex_jitter import vertex_jitter

    mesh, goal = target["mesh"], target["frames"].astype(np.float64)
    rest = np.repeat(mesh.vertices[None], goal.shape[0], 0)

    def row(frames: np.ndarray, verts: np.ndarray) -> dict[str, Any]:
        return {"err": float(np.abs(frames.astype(np.float64) - goal).mean()),
                "GD": geometric_deviation(verts, mesh.vertices, mesh.faces), "VJ": vertex_jitter(verts),
                "dV_R": 0.0, "seconds": None}

    return {"target": row(target["frames"], target["vertices"]),
            "keypoints-only": row(target["kp_frames"], target["kp_vertices"]),
            "static": row(target["static"], rest)}


def temporal_displacement(cfg: Any) -> float:
    """Mean ‖V_t − V^P_t‖ (px) of the run's final parameters (0 without the temporal module)."""
    from flexiclip.train.checkpoint import load_checkpoint
    from flexiclip.train.components import build_components

    if cfg.deformer != "poisson" or not cfg.temporal.enabled:
        return 0.0
    components = build_components(cfg)
    state = load_checkpoint(Path(cfg.out) / "checkpoint.pt")
    components.motion.load_state_dict(state["motion"])
    if hasattr(components.motion, "warm_rotations"):
        components.motion.warm_rotations = state.get("warm_rotations")
    with torch.no_grad():
        out = components.motion()
    return float((out.vertices - out.vertices_spatial).norm(dim=-1).mean())


def demo_row(method: str, overrides: list[str], out: Path, seed: int) -> dict[str, Any]:
    """The keyframes demo (``flexiclip demo``: Pip waves, 256 px, 24 frames, 150 steps) under ``method``.

    ``err`` is against the demo's ARAP keyframes target video (as ``evaluate.py`` renders it),
    ``key_err`` the mean distance (px) of all keypoints to the key poses at the key frames
    and ``flipped`` the flipped triangles of all frames (``key_poses.score``).
    """
    from benchmarks.quality.key_poses import score
    from flexiclip.commands.demo import demo_config
    from flexiclip.guidance.keyframes import load_keyframes

    cfg = demo_config(out / "demo" / f"seed{seed}" / method)
    cfg.seed = seed
    method_config(cfg, method if method in METHODS else "flexiclip")
    apply_overrides(cfg, overrides)  # the demo keeps its own early stop
    clipart, mesh = load_run_clipart(cfg)
    goal = keyframes_target(cfg, clipart, mesh)["frames"]
    row = run_one(cfg, goal)
    row["dV_R"] = temporal_displacement(cfg)
    times, keys, _ = load_keyframes(Path(cfg.keyframes), clipart.rig.keypoints, clipart.size)
    found = score(Path(cfg.out), np.asarray(times), np.asarray(keys), list(range(keys.shape[1])))
    return {"target": "demo", "method": method, "seed": seed, "overrides": overrides, **row,
            "key_err": found["key_err_mean"], "flipped": found["flipped"]}


def parse_variants(specs: list[str]) -> dict[str, list[str]]:
    """``LABEL:KEY=VALUE[,KEY=VALUE]`` → {label: ["KEY=VALUE", ...]} (flexiclip + overrides)."""
    variants: dict[str, list[str]] = {}
    for spec in specs:
        label, sep, rest = spec.partition(":")
        items = [x.strip() for x in rest.split(",") if x.strip()]
        if not sep or not label.strip() or not items or any("=" not in x for x in items):
            raise SystemExit(f"--variant wants LABEL:KEY=VALUE[,KEY=VALUE], got {spec!r}")
        if label in METHODS or label in REFERENCES:
            raise SystemExit(f"--variant label {label!r} is already a method or reference name")
        variants[label.strip()] = items
    return variants


def summarise(rows: list[dict[str, Any]], targets: list[str], methods: list[str]) -> list[dict[str, Any]]:
    """Mean ± std over seeds per (target, method), references first."""
    out = []
    for name in targets:
        for method in [*REFERENCES, *methods]:
            mine = [r for r in rows if r["target"] == name and r["method"] == method]
            if not mine:
                continue
            out.append({"target": name, "method": method, **group_stats(mine, COLUMNS)})
    return out


def markdown(summary: list[dict[str, Any]]) -> str:
    """``target | method | err ↓ | GD | VJ | dV_R | time s | runs`` with ``mean ± std`` cells."""
    lines = ["| target | method | " + " | ".join(HEAD[c] for c in COLUMNS) + " | time s | runs |",
             "|---" * (len(COLUMNS) + 4) + "|"]
    for e in summary:
        cells = [f"{fmt(e[c][0])} ± {fmt(e[c][1])}" if e["method"] not in REFERENCES else fmt(e[c][0])
                 for c in COLUMNS]
        name = f"*{e['method']}*" if e["method"] in REFERENCES else e["method"]
        secs = "—" if e["seconds"] is None else f"{e['seconds']:.0f}"
        lines.append(f"| {e['target']} | {name} | " + " | ".join(cells) + f" | {secs} | {e['n']} |")
    return "\n".join(lines)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--targets", nargs="*", default=list(TARGETS), choices=list(TARGETS))
    p.add_argument("--methods", nargs="*", default=None,
                   help=f"methods and variant labels (default: {' '.join(METHODS)} and every --variant)")
    p.add_argument("--variant", action="append", default=[], metavar="LABEL:KEY=VALUE,...",
                   help="flexiclip with RunConfig overrides, e.g. lrT1e-3:optim.lr_temporal=0.001 (repeatable)")
    p.add_argument("--seeds", nargs="*", type=int, default=[0, 1, 2])
    p.add_argument("--size", type=int, default=96)
    p.add_argument("--frames", type=int, default=16)
    p.add_argument("--steps", type=int, default=150)
    p.add_argument("--segments", type=int, default=3, help="Bézier segments per keypoint (all methods)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="RunConfig field for every run (repeatable)")
    p.add_argument("--out", default="runs/temporal_study")
    p.add_argument("--fresh", action="store_true", help="ignore rows.jsonl of an earlier run")
    p.add_argument("--demo", action="store_true",
                   help="instead: run the keyframes demo (Pip, 256 px, 24 frames, 150 steps) per method, seed 0")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    variants = parse_variants(args.variant)
    methods = args.methods or [*METHODS, *variants]
    unknown = [m for m in methods if m not in METHODS and m not in variants]
    if unknown:
        raise SystemExit(f"temporal_study: unknown method {', '.join(unknown)}; give a --variant for it")
    torch.set_num_threads(args.threads)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in args.targets:
        if not TARGETS[name].clipart.is_file():
            raise SystemExit(f"temporal_study: {name} needs {TARGETS[name].clipart} (the shared cliparts)")
    machine = machine_info()
    if args.demo:
        demo = []
        for method in methods:
            row = demo_row(method, variants.get(method, []), out, args.seeds[0])
            demo.append(row)
            print(json_row({k: v for k, v in row.items() if k != "final_losses"}),
                  flush=True)
        lines = ["| method | err ↓ | key err px ↓ | flipped | GD | VJ | dV_R px | steps | time s |",
                 "|---|---|---|---|---|---|---|---|---|"]
        lines += [f"| {r['method']} | {fmt(r['err'])} | {fmt(r['key_err'])} | {r['flipped']} | {fmt(r['GD'])} | "
                  f"{fmt(r['VJ'])} | {fmt(r['dV_R'])} | {r['steps']} | {r['seconds']:.0f} |" for r in demo]
        (out / "demo.json").write_text(json.dumps({"machine": machine, "runs": demo}, indent=2, default=str) + "\n",
                                       encoding="utf-8")
        print("\n".join(lines))
        return 0
    common_settings = {k: getattr(args, k) for k in ("size", "frames", "steps", "segments", "overrides")}
    store = out / "rows.jsonl"
    done: dict[tuple[str, str, int], dict[str, Any]] = {}
    if store.is_file() and not args.fresh:
        for line in store.read_text(encoding="utf-8").splitlines():
            row = json.loads(line)
            if row.get("settings") == common_settings and row.get("overrides") == variants.get(row["method"], []):
                done[(row["target"], row["method"], row["seed"])] = row
    elif store.is_file():
        store.unlink()
    rows: list[dict[str, Any]] = []
    start = time.perf_counter()
    for name in args.targets:
        spec = TARGETS[name]

        def config(seed: int, method: str, folder: Path | str) -> Any:
            cfg = base_config(spec.clipart, spec.prompt, out / name / f"seed{seed}" / method, args.size, args.frames,
                              args.steps, seed, "target", [*FIXED, *args.overrides], target=str(folder), device="cpu")
            cfg.trajectory.segments = args.segments
            method_config(cfg, method if method in METHODS else "flexiclip")
            return apply_overrides(cfg, variants.get(method, []))

        target = target_video(name, config(0, "flexiclip", "unused"))
        folder = write_png_folder(target["frames"], out / name / "target")
        for ref, row in reference_rows(target).items():
            rows.append({"target": name, "method": ref, "seed": None, **row})
        goal = target["frames"].astype(np.float64)
        for seed in args.seeds:
            for method in methods:
                key = (name, method, seed)
                if key in done:
                    rows.append(done[key])
                    continue
                cfg = config(seed, method, folder)
                row = run_one(cfg, goal)
                row["dV_R"] = temporal_displacement(cfg)
                row = {"target": name, "method": method, "seed": seed, "settings": common_settings,
                       "overrides": variants.get(method, []), **row}
                rows.append(row)
                with store.open("a", encoding="utf-8") as f:
                    f.write(json_row(row) + "\n")
                print(json_row({k: v for k, v in row.items() if k != "final_losses"}),
                      flush=True)
                print(f"[{time.perf_counter() - start:7.1f}s] {name} seed={seed} {method:<14} "
                      + " ".join(f"{c}={fmt(row[c])}" for c in COLUMNS) + f" ({row['seconds']:.1f}s)",
                      file=sys.stderr, flush=True)
    total = time.perf_counter() - start
    summary = summarise(rows, args.targets, methods)
    table = markdown(summary)
    doc = {"benchmark": "temporal_study", "settings": vars(args), "variants": variants, "machine": machine,
           "total_seconds": total, "summary": summary, "runs": rows}
    write_json(out / "results.json", doc)
    print(json.dumps({"benchmark": "temporal_study", "summary": summary}, allow_nan=False))
    text = (f"Target guidance on non-rigid targets ({', '.join(args.targets)}); {args.size} px, {args.frames} frames, "
            f"{args.steps} steps, {args.segments} Bézier segments, seeds {' '.join(map(str, args.seeds))}, "
            f"{args.threads} torch thread(s); mean ± std over seeds; this call {total / 60:.1f} min.\n\n{table}\n")
    (out / "results.md").write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
