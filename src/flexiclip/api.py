"""FlexiClip as a library: :func:`animate`, :func:`prepare`, :func:`export_run` and :func:`compute_metrics`.

These are the entry points the command line (``flexiclip.commands``), the batch
(``flexiclip.batch``) and the web app (``flexiclip.ui``) call; each raises a
:class:`~flexiclip.errors.FlexiClipError` (one line) for bad input and prints nothing.

>>> import flexiclip
>>> cfg = flexiclip.RunConfig.from_options({"clipart": flexiclip.example_path("pip.svg"),
...                                          "out": "runs/pip", "motion": "wave", "steps": 30})
>>> result = flexiclip.animate(cfg)                          # doctest: +SKIP
>>> result.files["gif"]                                      # doctest: +SKIP
PosixPath('runs/pip/animation.gif')
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flexiclip.clipart.clipart import Clipart
from flexiclip.errors import FlexiClipError, InputError
from flexiclip.mesh.mesh_config import MeshConfig
from flexiclip.mesh.mesh import Mesh
from flexiclip.rig.body import Body
from flexiclip.runs import layout
from flexiclip.runs.staging import clean_stale_staging, staged_replacement
from flexiclip.svg.security import DEFAULT_MAX_SVG_BYTES
from flexiclip.train.config import RunConfig
from flexiclip.train.config_io import load_config
from flexiclip.train.early_build import EarlyBuild
from flexiclip.train.trainer import StepCallback

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunResult:
    """What :func:`animate` produced.

    Attributes
    ----------
    run_dir : Path
        The run folder (``config.out``).
    files : dict of str to Path
        ``gif``, ``mp4``, ``contact_sheet``, ``trajectories`` and, when written, ``svg``,
        ``lottie`` and ``hq`` → their files in ``run_dir``.
    steps_run : int
        Optimisation steps done (all of a resumed run's, the earlier ones included).
    stopped : str or None
        ``"plateau"`` when the loss stopped improving before the last step, else None.
    final_loss : float
        The total loss of the last step (NaN when no step ran).
    seconds : float
        Optimisation time of this call.
    kept_files : list of str
        With ``replace``: the earlier run's files FlexiClip does not write, kept in the new run.
    rig : str
        Which rig the run used and where it came from, one line
        (:func:`~flexiclip.rig.rig.rig_line`: ``"rig: 13 keypoints from ..."``).
    """

    run_dir: Path
    files: dict[str, Path]
    steps_run: int
    stopped: str | None
    final_loss: float
    seconds: float = 0.0
    kept_files: list[str] = field(default_factory=list)
    rig: str = ""

    def summary(self, seconds: float) -> str:
        """The line ``flexiclip animate`` prints: steps, ``seconds`` taken and the animation files."""
        return (f"{self.steps_run} steps in {seconds:.1f} s; wrote {self.run_dir}/animation.gif, "
                f"animation.mp4{', animation.svg' if 'svg' in self.files else ''}"
                f"{', animation.json' if 'lottie' in self.files else ''}, contact_sheet.png")


def _check_shape(run_dir: Path, config: RunConfig) -> None:
    """Say in one line (a warning) when the run's meshes lost their shape, naming the frames:
    folded or flipped faces, faces stretched past 2x, a third of the figure thrown far."""
    from flexiclip.metrics.shape_integrity import run_shape_integrity

    try:
        report = run_shape_integrity(run_dir)
    except (FlexiClipError, ValueError) as exc:  # a run without meshes has nothing to check
        log.debug("shape check skipped: %s", exc)
        return
    if not report.passed:
        from flexiclip.motion.presets import available_motions

        hint = ("try a lower --amplitude or another --part" if config.motion in available_motions()
                else "the clip turns a limb far from its drawn pose; unmap it in retarget.json (--retarget)"
                if config.motion else "a part turned far from rest stretches the drawing at its joint")
        log.warning("the figure loses its shape: %s (%s)", report.describe(), hint)


def resume_config(run_dir: Path, *, steps: int | None = None, hq_scale: int | None = None) -> RunConfig:
    """The config of the run in ``run_dir``, to continue it with ``animate(..., resume=True)``.

    ``steps`` extends the run to that many steps; ``hq_scale`` changes the HQ video.

    Raises
    ------
    InputError
        ``run_dir`` holds no run (no ``config.yaml``), or a broken one.
    """
    run = Path(run_dir)
    if not (run / layout.CONFIG).exists():
        raise InputError(f"--resume: {run} holds no run to resume (no {layout.CONFIG})")
    cfg = load_config(run / layout.CONFIG)
    cfg.out = str(run)  # the folder may have moved since
    if steps is not None:
        cfg.optim.steps = steps
    if hq_scale is not None:
        cfg.hq_scale = hq_scale
    return cfg


def animate(config: RunConfig, *, progress: bool = False, replace: bool = False, resume: bool = False,
            callback: StepCallback | None = None, early: EarlyBuild | None = None) -> RunResult:
    """Optimise an animation and write the run folder ``config.out``.

    Parameters
    ----------
    config : RunConfig
        Validated and resolved here (:meth:`RunConfig.resolve`): bad options fail
        before anything is written.
    progress : bool
        Show a progress bar on stderr.
    replace : bool
        ``--overwrite``: an earlier run in the folder is replaced as a whole once the
        new one has finished (:func:`~flexiclip.runs.staging.staged_replacement`); an
        interrupted or failed run leaves it as it was.
    resume : bool
        ``--resume``: continue the run in the folder from its ``checkpoint.pt``
        (``config`` from :func:`resume_config`).
    callback : callable, optional
        ``callback(step, total_steps, record)`` after every step; an exception it
        raises stops the run.
    early : EarlyBuild, optional
        The console script's helper process (:mod:`flexiclip.train.early_build`): the clipart
        and mesh built while torch was imported, and a second core for the writers.

    Raises
    ------
    InputError
        Bad options, or the folder already holds a run and neither ``replace`` nor
        ``resume`` is given.
    """
    from flexiclip.train.animate import animate as run_animation

    out = Path(config.out)
    earlier = layout.run_marker(out)
    if earlier and not (resume or replace):
        raise InputError(f"{out} already holds a run ({earlier}); use --resume to continue it, "
                         "--overwrite to replace it, or another --out")
    kept: list[str] = []
    if resume or not earlier:
        clean_stale_staging(out)
        result = run_animation(config, resume=resume, progress=progress, callback=callback, early=early)
    else:
        try:
            with staged_replacement(out) as staged:
                result = run_animation(config, progress=progress, out_dir=staged.path, callback=callback,
                                       early=early)
        except FlexiClipError as exc:
            raise type(exc)(f"{exc} (--overwrite: the new run was discarded; {out} still holds the earlier run)"
                            ) from None
        kept = staged.carried
    _check_shape(out, config)
    o = result.outputs
    found = {"gif": o.gif, "mp4": o.mp4, "svg": o.svg, "lottie": o.lottie, "hq": o.hq, "webp": o.webp,
             "contact_sheet": o.contact_sheet, "trajectories": o.trajectories}
    stopped = result.final_losses.get("stopped")
    return RunResult(run_dir=out, files={k: out / Path(p).name for k, p in found.items() if p is not None},
                     steps_run=result.steps_done, stopped=None if stopped is None else str(stopped),
                     final_loss=float(result.final_losses.get("total", math.nan)), seconds=result.seconds,
                     kept_files=kept, rig=result.rig_line)


@dataclass
class PrepareResult:
    """What :func:`prepare` produced: the loaded clipart, its mesh and the files written."""

    clipart: Clipart
    mesh: Mesh
    rig_json: Path
    mesh_npz: Path
    mesh_png: Path
    body: Body


def prepare(clipart: Path, out: Path, *, size: int = 256, keypoints: Path | None = None,
            skeleton: Path | None = None, layers: Path | None = None, rig: Path | None = None,
            auto_rig: bool = False, mesh_config: MeshConfig | None = None,
            max_svg_bytes: int = DEFAULT_MAX_SVG_BYTES, max_path_commands: int = 200_000) -> PrepareResult:
    """Load ``clipart``, build its rig and mesh, and write ``rig.json``, ``mesh.npz``, ``mesh.png`` into ``out``.

    Everything is computed before anything is written, so bad input leaves an
    existing ``out`` untouched; each file is written atomically. The rig options are
    those of :func:`flexiclip.clipart.load.load` (``auto_rig``: ignore rig files beside
    the clipart).
    """
    from flexiclip.clipart.load import load
    from flexiclip.export.previews import write_mesh_preview
    from flexiclip.io_utils import atomic_write, inside
    from flexiclip.mesh.build_mesh import build_mesh
    from flexiclip.mesh.mesh_io import save_mesh_npz
    from flexiclip.rig.body_labels import body_of, label_rig
    from flexiclip.rig.label_positions import part_label_positions
    from flexiclip.rig.rig_json import save_rig_json

    loaded = load(clipart, size=size, keypoints=keypoints, skeleton=skeleton, layers=layers, rig=rig,
                  auto_rig_only=auto_rig, max_svg_bytes=max_svg_bytes, max_path_commands=max_path_commands)
    mesh = build_mesh(loaded, mesh_config)
    body = body_of(loaded.rig, loaded.alpha > 0.5, loaded.size)  # written into rig.json, for users to fix
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rig_json = inside(out, layout.RIG)
    atomic_write(rig_json, lambda p: save_rig_json(label_rig(loaded.rig, body), p, loaded.size))
    mesh_npz = inside(out, layout.MESH)
    atomic_write(mesh_npz, lambda p: save_mesh_npz(mesh, p))
    labels = part_label_positions(loaded.rig.keypoints, body)
    mesh_png = write_mesh_preview(loaded, mesh, inside(out, layout.MESH_PREVIEW), labels=labels)
    log.info("prepared %s: %d keypoints, %d faces", loaded.name, loaded.rig.num_keypoints, mesh.num_faces)
    return PrepareResult(loaded, mesh, rig_json, mesh_npz, mesh_png, body)


def export_run(run_dir: Path, kinds: tuple[str, ...] | list[str] | None = None, *,
               clipart: Path | None = None, background: str | None = None) -> list[Path]:
    """Rebuild the animation files of a finished run without optimising again.

    Parameters
    ----------
    run_dir : Path
        A folder written by :func:`animate`.
    kinds : sequence of str, optional
        Subset of ``("lottie", "svg", "gif", "mp4", "webp")`` (:data:`~flexiclip.runs.write.EXPORT_KINDS`);
        None: all. Vector kinds are skipped for raster cliparts.
    clipart : Path, optional
        The clipart, when not at the path recorded in ``config.yaml``.
    background : str, optional
        ``--background`` of the GIF and MP4 (None: the run's, from ``config.yaml``).

    Returns
    -------
    list of Path
        The files written, in the order gif, mp4, svg, lottie.

    Raises
    ------
    InputError
        ``run_dir`` is not a run folder, or a part of it is missing or inconsistent.
    """
    import numpy as np
    import torch

    from flexiclip.clipart.load import load
    from flexiclip.mesh.mesh_io import load_mesh_npz
    from flexiclip.runs.read import read_vertices
    from flexiclip.runs.write import EXPORT_KINDS, export_frame_texts, render_export_frames, write_exports

    kinds = EXPORT_KINDS if kinds is None else tuple(kinds)
    run = layout.require_run_dir(run_dir)
    for name in (layout.CONFIG, layout.MESH, layout.MESHES):
        if not (run / name).is_file():
            raise InputError(f"{run} has no {name}; it is not a complete run (rerun `flexiclip animate`)")
    cfg = load_config(run / layout.CONFIG)
    if background is not None:
        cfg.background = background
        cfg.validate()
    source = Path(cfg.clipart) if clipart is None else Path(clipart)
    if clipart is None and not source.is_absolute() and (run / source).is_file():
        source = run / source  # a portable run (the web app's zip) names its clipart beside config.yaml
    if not source.is_file():
        raise InputError(f"the run's clipart {source} is not found; pass it with --clipart PATH")
    rig = run / layout.RIG
    own_rig = rig.is_file()
    opt = lambda v: None if v is None or own_rig else Path(v)  # noqa: E731 - the run's rig.json wins
    loaded = load(source, size=cfg.size, rig=rig if own_rig else opt(cfg.rig), keypoints=opt(cfg.keypoints),
                  skeleton=opt(cfg.skeleton), layers=opt(cfg.layers), auto_rig_only=cfg.auto_rig and not own_rig,
                  max_svg_bytes=int(cfg.max_svg_mb * 1e6), max_path_commands=cfg.max_path_commands)
    mesh = load_mesh_npz(run / layout.MESH)
    vertices = read_vertices(run, mesh.num_vertices)
    if loaded.shapes and int(np.asarray(mesh.point_face).shape[0]) != sum(len(s.points) for s in loaded.shapes):
        raise InputError(f"{source} does not match the run's mesh.npz (its SVG points differ); "
                         "pass the run's own clipart with --clipart")
    frames = texts = None
    if {"gif", "mp4", "webp"} & set(kinds):
        v32 = torch.as_tensor(vertices, dtype=torch.float32)  # the run's own precision
        texts = export_frame_texts(loaded, mesh, v32, cfg.size)  # the SVG frames and their pictures: made once
        frames = render_export_frames(cfg, loaded, mesh, v32, texts)
    return list(write_exports(cfg, loaded, mesh, vertices, frames, run, kinds=kinds, frame_texts=texts).values())


@functools.lru_cache(maxsize=4)
def _scorer(kind: str, spec: str, device: str) -> Any:
    """The CLIP (``kind`` ``clip``) or X-CLIP scorer ``spec`` (hub id, folder or ``tiny``), loaded once."""
    if kind == "clip":
        from flexiclip.metrics.clip_identity import ClipIdentity

        return ClipIdentity.from_spec(spec, device)
    from flexiclip.metrics.xclip_alignment import XClipAlignment

    return XClipAlignment.from_spec(spec, device)


def compute_metrics(run_dir: Path, *, clip: str | None = None, xclip: str | None = None,
                    device: str = "auto") -> dict[str, Any]:
    """Compute a finished run's metrics and write them to its ``metrics.json``.

    Parameters
    ----------
    run_dir : Path
        A folder written by :func:`animate`.
    clip, xclip : str, optional
        CLIP / X-CLIP model (hub id, folder, or ``tiny``: a tiny random test model); the
        metric is skipped without one.
    device : str
        Where the models run: ``auto``, ``cpu`` or ``cuda``.

    Returns
    -------
    dict
        :func:`~flexiclip.metrics.run_metrics.compute_run_metrics`'s result.
    """
    from flexiclip.hardware import resolve_device
    from flexiclip.metrics.run_metrics import compute_run_metrics, write_metrics_json

    run = layout.require_run_dir(run_dir)
    where = str(resolve_device(device)) if clip is not None or xclip is not None else "cpu"
    metrics = compute_run_metrics(run, clip=None if clip is None else _scorer("clip", clip, where),
                                  xclip=None if xclip is None else _scorer("xclip", xclip, where))
    write_metrics_json(run, metrics)
    return metrics
