"""Benchmark runs of ``animate``: methods, configs, cliparts, targets, and one result row per run.

Shared by :mod:`benchmarks.quality.evaluate` (the metrics table), :mod:`benchmarks.quality.demo_error`
and the studies of :mod:`benchmarks.studies`. A *method* is a set of RunConfig switches
(:data:`METHODS`); a *target* is the video a run is fitted to, rendered exactly like the
run's exported frames so that the pixel error to it means something.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks._lib.paths import SHARED_CLIPARTS

DEFAULT_CLIPARTS = SHARED_CLIPARTS

METHODS = ("flexiclip", "no-temporal", "no-flow", "arap")
"""Method names, in table order."""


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
    cfg.render.size = size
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
    from flexiclip.guidance.target import load_target_video

    rgb = load_target_video(Path(cfg.target), cfg.size, cfg.frames)
    return rgb.permute(0, 2, 3, 1).numpy().astype(np.float64) * 255.0


def pixel_error(run_dir: Path, target: np.ndarray | None) -> float | None:
    """Mean |frame − target| over frames, pixels and channels (0–255); None without a target."""
    if target is None:
        return None
    try:
        from flexiclip.runs.read import read_frames
    except ImportError:  # an older library (--compare REF) kept it in metrics
        from flexiclip.metrics.run_folder import read_frames  # type: ignore[no-redef]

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
