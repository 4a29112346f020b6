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
  (``benchmarks/procedural_motion.py``; ``--motion sway`` for all, ``--motion auto``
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

    python benchmarks/evaluate.py [--cliparts ../shared/cliparts] [--names bat2 ...]
        [--methods flexiclip no-temporal no-flow arap] [--guidance keyframes]
        [--motion sway] [--size 128] [--frames 24] [--steps 200] [--seed 0]
        [--out runs/evaluate]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from procedural_motion import MOTIONS, make_motion, write_keyframes  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
DEFAULT_CLIPARTS = REPO.parent / "shared" / "cliparts"

METHODS = ("flexiclip", "no-temporal", "no-flow", "arap")
"""Method names, in table order."""

REFERENCE = "target"
"""Row name of the target motion's own metrics (a reference, not a method)."""

ARROW = {"higher": "↑", "lower": "↓"}
BETTER = {"MV": "higher", "TC": "lower", "GD": "lower", "DS": "lower", "AE": "higher", "CLIP": "higher",
          "XCLIP": "higher", "err": "lower"}
LABEL = {"XCLIP": "X-CLIP", "err": "err"}

#: ``--motion auto``: a procedural motion close to each sample clipart's prompt.
AUTO_MOTION = {"bat2": "wave", "dolphin2": "wave", "man_dance": "sway", "man_jump": "jump", "man_rap": "sway",
               "woman_wave": "sway"}


# ------------------------------------------------------------------ configs
def method_config(cfg: Any, method: str) -> Any:
    """Apply ``method``'s switches to a RunConfig (in place) and return it."""
    if method == "flexiclip":
        pass
    elif method == "no-temporal":
        cfg.temporal.enabled = False
    elif method == "no-flow":
        cfg.optim.use_flow = False
    elif method == "arap":
        cfg.deformer = "arap"
    else:
        raise ValueError(f"unknown method {method!r}; choose from {', '.join(METHODS)}")
    return cfg


def apply_overrides(cfg: Any, overrides: list[str]) -> Any:
    """Set ``section.field=value`` entries (value parsed as YAML) on a RunConfig, in place."""
    import dataclasses

    import yaml

    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep:
            raise SystemExit(f"--set wants KEY=VALUE (e.g. optim.grad_clip=0), got {item!r}")
        *path, last = key.strip().split(".")
        obj = cfg
        for part in path:
            obj = getattr(obj, part, None)
        if obj is None or not dataclasses.is_dataclass(obj) or last not in {f.name for f in dataclasses.fields(obj)}:
            raise SystemExit(f"--set: {key!r} is not a RunConfig field")
        value = yaml.safe_load(text)
        current = getattr(obj, last)
        if isinstance(value, str) and isinstance(current, (int, float)) and not isinstance(current, bool):
            try:  # YAML reads "1e-3" as a string
                value = float(value)
            except ValueError:
                raise SystemExit(f"--set: {key} wants a number, got {text!r}") from None
        if isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        setattr(obj, last, tuple(value) if isinstance(value, list) else value)
    return cfg


def base_config(clipart: Path, prompt: str, out: Path, size: int, frames: int, steps: int, seed: int,
                guidance: str, overrides: list[str] | None = None, **kw: Any) -> Any:
    """A RunConfig for one benchmark run (CPU, no progress bar, defaults otherwise).

    ``overrides`` are ``section.field=value`` strings applied last (``--set``).
    """
    from flexiclip.train.config import RunConfig

    cfg = RunConfig(clipart=str(clipart), prompt=prompt, out=str(out), size=size, frames=frames, seed=seed,
                    guidance=guidance, **kw)
    cfg.optim.steps = steps
    cfg.optim.checkpoint_every = max(steps, 1)  # one checkpoint at the end: less I/O
    return apply_overrides(cfg, overrides or [])


def find_cliparts(folder: Path, names: list[str] | None) -> list[tuple[str, Path]]:
    """``(name, svg)`` for each ``folder/NAME/NAME_scaled.svg`` (or ``NAME.svg``), sorted by name."""
    folder = Path(folder)
    if not folder.is_dir():
        raise SystemExit(f"evaluate: clipart folder {folder} not found (use --cliparts)")
    found = []
    for sub in sorted(p for p in folder.iterdir() if p.is_dir()):
        for candidate in (sub / f"{sub.name}_scaled.svg", sub / f"{sub.name}.svg"):
            if candidate.is_file():
                found.append((sub.name, candidate))
                break
    if names:
        missing = sorted(set(names) - {n for n, _ in found})
        if missing:
            raise SystemExit(f"evaluate: no clipart named {', '.join(missing)} in {folder}")
        found = [(n, p) for n, p in found if n in names]
    if not found:
        raise SystemExit(f"evaluate: no NAME/NAME_scaled.svg cliparts in {folder}")
    return found


def read_prompts(folder: Path) -> dict[str, str]:
    path = Path(folder) / "prompts.json"
    return json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}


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


# ------------------------------------------------------------------ targets
def load_run_clipart(cfg: Any) -> tuple[Any, Any]:
    """The clipart and rest mesh exactly as ``animate`` builds them for ``cfg``."""
    from flexiclip.mesh.build_mesh import build_mesh
    from flexiclip.train.components import load_clipart_for

    clipart = load_clipart_for(cfg)
    mesh = build_mesh(clipart, cfg.mesh)
    return clipart, mesh


def keyframes_target(cfg: Any, clipart: Any, mesh: Any) -> dict[str, Any]:
    """The keyframes target as the run sees it, rendered like the exported frames.

    The same steps as :func:`flexiclip.train.components.keyframes_target_video`
    (keyframes → spline in-betweens → ARAP → render), at the export supersampling.

    Returns
    -------
    dict
        ``frames`` ``(N, H, W, 3)`` float 0–255, ``poses`` ``(N, M, 2)``, ``vertices``
        ``(N, V, 2)`` and ``static`` (the rest pose repeated, rendered the same way).
    """
    import dataclasses

    from flexiclip.deform.arap import ARAPDeformer
    from flexiclip.guidance.keyframes import interpolate_poses, load_keyframes
    from flexiclip.render.mesh_renderer import MeshRenderer

    times, keys, loop = load_keyframes(Path(cfg.keyframes), clipart.rig.keypoints, clipart.size)
    poses = interpolate_poses(times, keys, cfg.frames, loop)
    render_cfg = dataclasses.replace(cfg.render, supersample=cfg.export_supersample)
    renderer = MeshRenderer.from_clipart(clipart, mesh, render_cfg)
    with torch.no_grad():
        verts = ARAPDeformer(mesh)(torch.as_tensor(poses, dtype=torch.float32))
        rest = torch.as_tensor(mesh.vertices, dtype=torch.float32)[None].expand(cfg.frames, -1, -1)
        video, static = renderer(verts).rgb, renderer(rest).rgb

    def to255(rgb: torch.Tensor) -> np.ndarray:  # as the exported PNGs are quantised
        return np.floor(rgb.clamp(0, 1).permute(0, 2, 3, 1).numpy().astype(np.float64) * 255.0 + 0.5)

    return {"frames": to255(video), "static": to255(static), "poses": poses,
            "vertices": verts.numpy().astype(np.float64)}


def target_reference(target: dict[str, Any], mesh: Any) -> dict[str, Any]:
    """Metrics of the target motion itself (a reference row), and the motionless error."""
    from flexiclip.metrics.animation_energy import animation_energy
    from flexiclip.metrics.deformation_smoothness import deformation_smoothness
    from flexiclip.metrics.geometric_deviation import geometric_deviation
    from flexiclip.metrics.motion_vibrancy import motion_vibrancy
    from flexiclip.metrics.temporal_consistency import temporal_consistency

    poses = target["poses"]
    return {"MV": motion_vibrancy(poses), "TC": temporal_consistency(target["frames"] / 255.0),
            "GD": geometric_deviation(target["vertices"], mesh.vertices, mesh.faces),
            "DS": deformation_smoothness(poses), "AE": animation_energy(poses), "CLIP": None, "XCLIP": None,
            "err": 0.0, "static_err": float(np.abs(target["static"] - target["frames"]).mean())}


def file_target(cfg: Any) -> np.ndarray:
    """``(N, H, W, 3)`` float 0–255: the target video as the guidance loads it."""
    from flexiclip.guidance.target_guidance import load_target_video

    rgb = load_target_video(Path(cfg.target), cfg.size, cfg.frames)
    return rgb.permute(0, 2, 3, 1).numpy().astype(np.float64) * 255.0


def pixel_error(run_dir: Path, target: np.ndarray | None) -> float | None:
    """Mean |frame − target| over frames, pixels and channels (0–255); None without a target."""
    if target is None:
        return None
    from flexiclip.runs.read import read_frames

    frames = read_frames(Path(run_dir)).astype(np.float64)
    if frames.shape != target.shape:
        raise ValueError(f"frames {frames.shape} and target {target.shape} differ")
    return float(np.abs(frames - target).mean())


def find_target_file(target_dir: Path, name: str) -> Path:
    """``DIR/NAME`` (PNG folder) or ``DIR/NAME.<video>``."""
    for candidate in [target_dir / name] + [target_dir / f"{name}{s}" for s in (".gif", ".mp4", ".webm", ".png")]:
        if candidate.exists():
            return candidate
    raise SystemExit(f"evaluate: no target for {name} in {target_dir} (want {name}/ frames or {name}.gif/.mp4)")


# ------------------------------------------------------------------ running
def run_one(cfg: Any, target: np.ndarray | None, clip: Any = None, xclip: Any = None) -> dict[str, Any]:
    """``animate(cfg)`` then metrics, pixel error and times → one result row."""
    from flexiclip.metrics.run_metrics import compute_run_metrics
    from flexiclip.train.animate import animate

    t0 = time.perf_counter()
    result = animate(cfg, progress=False)
    wall = time.perf_counter() - t0
    metrics = compute_run_metrics(cfg.out, clip=clip, xclip=xclip)
    row = {k: metrics[k] for k in ("MV", "TC", "GD", "DS", "AE", "VJ", "CLIP", "XCLIP")}
    row.update(err=pixel_error(Path(cfg.out), target), seconds=wall, optimise_seconds=result.seconds,
               steps=result.steps_done, final_losses=result.final_losses, skipped=metrics["skipped"],
               run_dir=str(cfg.out))
    return row


def metric_columns(rows: list[dict[str, Any]]) -> list[str]:
    """Metric columns present (a metric that is None in every row is left out)."""
    cols = [k for k in ("MV", "TC", "GD", "DS", "AE", "CLIP", "XCLIP", "err")
            if any(r.get(k) is not None for r in rows)]
    return cols


def mean_std(values: list[float]) -> tuple[float, float]:
    """Mean and (sample) standard deviation; std 0 for one value."""
    if not values:
        return math.nan, math.nan
    return statistics.fmean(values), statistics.stdev(values) if len(values) > 1 else 0.0


def finite_or_none(value: float) -> float | None:
    """``value``, or None for NaN/inf (not JSON numbers)."""
    return value if math.isfinite(value) else None


def group_stats(rows: list[dict], columns: list[str]) -> dict:
    """``{column: [mean, std], "seconds": mean, "n": count}`` over the rows of one table cell group.

    Missing values (None) are skipped; NaN/inf become None (JSON)."""
    entry: dict = {"n": len(rows)}
    for c in columns:
        m, s = mean_std([r[c] for r in rows if r.get(c) is not None])
        entry[c] = [finite_or_none(m), finite_or_none(s)]
    times = [r["seconds"] for r in rows if r.get("seconds") is not None]
    entry["seconds"] = finite_or_none(mean_std(times)[0]) if times else None
    return entry


def header(cols: list[str]) -> str:
    """``MV ↑`` … for the table head."""
    return " | ".join(f"{LABEL.get(c, c)} {ARROW[BETTER[c]]}" for c in cols)


def fmt(value: Any, digits: int = 3) -> str:
    return "—" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def markdown_table(rows: list[dict[str, Any]], methods: list[str]) -> str:
    """Means per method (the target's own metrics first), then one row per clipart and method."""
    cols = metric_columns(rows)
    order = ([REFERENCE] if any(r["method"] == REFERENCE for r in rows) else []) + list(methods)

    def secs(value: Any) -> str:
        return "—" if value is None else fmt(value, 1)

    lines = [f"| method | {header(cols)} | time s |", "|---" * (len(cols) + 2) + "|"]
    for m in order:
        mine = [r for r in rows if r["method"] == m]
        vals = [fmt(mean_std([r[c] for r in mine if r.get(c) is not None])[0]) for c in cols]
        times = [r["seconds"] for r in mine if r.get("seconds") is not None]
        name = f"*{m} (reference)*" if m == REFERENCE else f"**{m}**"
        lines.append(f"| {name} (mean of {len(mine)}) | " + " | ".join(vals)
                     + f" | {secs(mean_std(times)[0] if times else None)} |")
    lines += ["", f"| clipart | motion | method | {header(cols)} | time s |", "|---" * (len(cols) + 4) + "|"]
    for r in sorted(rows, key=lambda r: (r["clipart"], order.index(r["method"]))):
        lines.append(f"| {r['clipart']} | {r.get('motion') or '—'} | {r['method']} | "
                     + " | ".join(fmt(r.get(c)) for c in cols) + f" | {secs(r.get('seconds'))} |")
    static = {r["clipart"]: r["static_err"] for r in rows if r.get("static_err") is not None}
    if static:
        lines += ["", "err of the motionless clipart (rest pose every frame): "
                  + ", ".join(f"{k} {v:.3f}" for k, v in static.items())
                  + f" (mean {statistics.fmean(static.values()):.3f})."]
    return "\n".join(lines)


def machine_info() -> dict[str, Any]:
    """What the numbers were measured on (and which code: commit plus locally changed files)."""
    import subprocess

    def git(*cmd: str) -> str | None:
        try:
            return subprocess.run(["git", *cmd], cwd=REPO, capture_output=True, text=True, timeout=10,
                                  check=True).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return None

    import hashlib

    changed = git("status", "--porcelain", "--", "src")
    diff = git("diff", "HEAD", "--", "src")
    return {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
            "cpu_count": os.cpu_count(), "python": platform.python_version(), "torch": torch.__version__,
            "torch_threads": torch.get_num_threads(), "load_average": list(os.getloadavg()),
            "git_commit": git("rev-parse", "--short", "HEAD"),
            "src_changes": changed.splitlines() if changed else [],
            "src_diff_sha1": hashlib.sha1(diff.encode()).hexdigest()[:12] if diff else None}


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
    (out / "results.json").write_text(json.dumps(doc, indent=2, allow_nan=False, default=str) + "\n",
                                      encoding="utf-8")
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
