"""``flexiclip export RUN_DIR``: rebuild a finished run's animation files without optimising.

Reads the run's ``config.yaml`` (clipart path, size, fps, render settings),
``mesh.npz`` (rest mesh with the SVG point binding), ``rig.json`` and
``meshes.npz`` (the per-frame vertices), reloads the clipart, and rewrites the
chosen exports through the same writers as ``flexiclip animate``
(:func:`flexiclip.train.run_outputs.write_exports`), atomically and only inside
the run folder.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from flexiclip.errors import InputError

#: Flag → export kind of ``write_exports``.
EXPORT_FLAGS = {"lottie": "animation.json", "svg": "frames/*.svg + animation.svg",
                "gif": "animation.gif + frames/*.png", "mp4": "animation.mp4 + frames/*.png"}


def add_export_arguments(p: argparse.ArgumentParser) -> None:
    """The ``export`` subcommand's options."""
    from flexiclip.commands.animate import add_threads_option

    p.add_argument("run_dir", type=Path, help="run folder written by `flexiclip animate`")
    for kind, files in EXPORT_FLAGS.items():
        p.add_argument(f"--{kind}", action="store_true", help=f"rebuild {files}")
    p.add_argument("--clipart", type=Path, default=None,
                   help="the run's clipart, when it has moved since the run (default: the path in config.yaml)")
    add_threads_option(p)


def _read_vertices(run: Path, num_vertices: int) -> np.ndarray:
    from flexiclip.metrics.run_folder import read_meshes

    try:
        vertices, _, _ = read_meshes(run)
    except ValueError as exc:
        raise InputError(f"{run / 'meshes.npz'} is not usable ({exc}); rerun `flexiclip animate`") from None
    v = np.asarray(vertices, dtype=np.float64)
    if v.ndim != 3 or v.shape[1:] != (num_vertices, 2) or v.shape[0] < 1:
        raise InputError(f"{run}/meshes.npz holds vertices of shape {v.shape}, but mesh.npz has "
                         f"{num_vertices} vertices; rerun `flexiclip animate`")
    if not np.isfinite(v).all():
        raise InputError(f"{run}/meshes.npz holds NaN or infinite vertices; rerun `flexiclip animate`")
    return v


def export_run(run_dir: Path, kinds: tuple[str, ...], clipart_path: Path | None = None) -> dict[str, Path]:
    """Rebuild the exports ``kinds`` of the run folder ``run_dir``.

    Parameters
    ----------
    run_dir : Path
        A folder written by ``flexiclip animate``.
    kinds : tuple of str
        Subset of ``flexiclip.train.run_outputs.EXPORT_KINDS``.
    clipart_path : Path, optional
        The clipart, when not at the path recorded in ``config.yaml``.

    Returns
    -------
    dict
        Output name → path written.

    Raises
    ------
    InputError
        ``run_dir`` is not a run folder, or a part of it is missing or inconsistent.
    """
    import torch

    from flexiclip.clipart.load import load
    from flexiclip.metrics.run_folder import require_run_dir
    from flexiclip.mesh.mesh_io import load_mesh_npz
    from flexiclip.train.config import load_config
    from flexiclip.train.run_outputs import render_export_frames, write_exports

    run = require_run_dir(run_dir)
    for name in ("config.yaml", "mesh.npz", "meshes.npz"):
        if not (run / name).is_file():
            raise InputError(f"{run} has no {name}; it is not a complete run (rerun `flexiclip animate`)")
    cfg = load_config(run / "config.yaml")
    source = Path(cfg.clipart) if clipart_path is None else Path(clipart_path)
    if not source.is_file():
        raise InputError(f"the run's clipart {source} is not found; pass it with --clipart PATH")
    rig = run / "rig.json"
    opt = lambda v: None if v is None else Path(v)  # noqa: E731
    clipart = load(source, size=cfg.size, rig=rig if rig.is_file() else opt(cfg.rig),
                   keypoints=None if rig.is_file() else opt(cfg.keypoints),
                   skeleton=None if rig.is_file() else opt(cfg.skeleton),
                   layers=None if rig.is_file() else opt(cfg.layers),
                   auto_rig_only=cfg.auto_rig and not rig.is_file(),
                   max_svg_bytes=int(cfg.max_svg_mb * 1e6), max_path_commands=cfg.max_path_commands)
    mesh = load_mesh_npz(run / "mesh.npz")
    vertices = _read_vertices(run, mesh.num_vertices)
    if clipart.shapes and int(np.asarray(mesh.point_face).shape[0]) != sum(len(s.points) for s in clipart.shapes):
        raise InputError(f"{source} does not match the run's mesh.npz (its SVG points differ); "
                         "pass the run's own clipart with --clipart")
    frames = None
    if {"gif", "mp4"} & set(kinds):
        frames = render_export_frames(cfg, clipart, mesh, torch.as_tensor(vertices, dtype=torch.float32))
    return write_exports(cfg, clipart, mesh, vertices, frames, run, kinds=kinds)


def run_export(args: argparse.Namespace) -> int:
    """``flexiclip export``: prints one line per file written."""
    from flexiclip.commands.animate import apply_threads
    from flexiclip.train.run_outputs import EXPORT_KINDS

    apply_threads(args.threads)
    kinds = tuple(k for k in EXPORT_KINDS if getattr(args, k, False)) or EXPORT_KINDS
    written = export_run(args.run_dir, kinds, args.clipart)
    if not written:
        print(f"{args.run_dir}: nothing to export (vector exports need an SVG clipart)")
    for name, path in written.items():
        print(f"wrote {name}: {path}")
    return 0
