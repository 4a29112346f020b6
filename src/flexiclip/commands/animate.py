"""``flexiclip animate``: optimise an animation and write the run folder."""

from __future__ import annotations

import argparse
import logging
import sys
import time
from collections.abc import Callable
from pathlib import Path

from flexiclip.errors import FlexiClipError

log = logging.getLogger(__name__)

RUN_MARKERS = ("config.yaml", "checkpoint.pt", "trajectories.json")


def add_threads_option(p: argparse.ArgumentParser) -> None:
    """``--threads``: CPU threads for torch (0 = automatic)."""
    p.add_argument("--threads", type=int, default=0,
                   help="CPU threads for torch (default: cores − 1, at most 4, at least 1)")


def default_threads(cpu_count: int | None) -> int:
    """Threads for CPU runs: one core left free, at most 4.

    torch's default (every core) stalls badly whenever anything else runs: on a
    2-core machine with the other core busy a demo step went from 0.9 s (1 thread)
    to 18 s (2 threads). The small per-frame ops here gain little beyond 4 threads.
    """
    return max(1, min(4, (cpu_count or 2) - 1))


def apply_threads(threads: int) -> None:
    """Set torch's CPU thread count (``0``: :func:`default_threads`)."""
    import os

    import torch

    torch.set_num_threads(threads if threads > 0 else default_threads(os.cpu_count()))


def add_animate_arguments(p: argparse.ArgumentParser, add_rig_options: Callable[[argparse.ArgumentParser], None]) -> None:
    """Options of ``flexiclip animate`` (they map onto :class:`~flexiclip.train.config.RunConfig`)."""
    p.add_argument("clipart", type=Path, help="SVG, PNG, WebP or JPEG clipart")
    p.add_argument("--prompt", default="", help="text prompt (required for --guidance sds)")
    p.add_argument("--out", type=Path, required=True, help="run folder")
    p.add_argument("--frames", type=int, default=24, help="number of frames (default 24)")
    p.add_argument("--fps", type=int, default=10, help="playback frames per second (default 10)")
    p.add_argument("--size", type=int, default=256, help="canvas size in px (default 256)")
    p.add_argument("--steps", type=int, default=None, help="optimisation steps (default 700)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--guidance", default="sds", choices=["sds", "target", "keyframes"])
    p.add_argument("--model", default=None, help="text-to-video hub id, local folder, or tiny-random")
    p.add_argument("--target", type=Path, help="target video (GIF/MP4) or folder of frames (--guidance target)")
    p.add_argument("--keyframes", type=Path, help="keyframes JSON (--guidance keyframes)")
    p.add_argument("--motion", default=None, metavar="NAME",
                   help="built-in motion (see `flexiclip motions`); implies keyframes guidance")
    p.add_argument("--cycles", type=float, default=1.0, help="repetitions of the built-in motion (default 1)")
    p.add_argument("--amplitude", type=float, default=1.0, help="size of the built-in motion (default 1)")
    p.add_argument("--segments", type=int, default=None,
                   help="cubic segments per keypoint trajectory (default: from the key poses; one per 8 "
                        "frames for --guidance target; 1 for sds)")
    p.add_argument("--deformer", default="poisson", choices=["poisson", "arap"],
                   help="poisson = FlexiClip; arap = AniClipart-style baseline")
    p.add_argument("--posing-iterations", type=int, default=5,
                   help="rotation-aware posing iterations (0 = the paper's J0 = I posing; default 5)")
    p.add_argument("--no-temporal", action="store_true", help="ablation: no temporal Jacobians (J = J^P)")
    p.add_argument("--no-flow", action="store_true", help="ablation: no flow-matching loss")
    p.add_argument("--no-augment", action="store_true", help="no frame augmentation for the diffusion prior")
    p.add_argument("--lr", type=float, default=None, help="Adam lr of the trajectory MLP (default 0.005)")
    p.add_argument("--lr-temporal", type=float, default=None, help="Adam lr of the temporal module")
    p.add_argument("--flow-weight", type=float, default=None,
                   help="λ of L_SDS + λ·L_flow (default 15, the paper; see benchmarks/README.md, temporal_study)")
    p.add_argument("--guidance-scale", type=float, default=None, help="classifier-free guidance scale (default 50)")
    p.add_argument("--checkpoint-every", type=int, default=None, help="steps between checkpoints (default 50)")
    p.add_argument("--train-size", type=int, default=None,
                   help="optimise offline priors at most at this size, export at --size (default 128; 0 = --size)")
    p.add_argument("--plateau-patience", type=int, default=None,
                   help="stop early after N steps without 1%% gain of the loss (default: 6 offline, "
                        "40 for --guidance sds; 0 = never)")
    p.add_argument("--hq-scale", type=int, default=None,
                   help="also write animation_hq.mp4 from vector frames at N× size (default 0: none)")
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    p.add_argument("--resume", action="store_true", help="continue the run in --out from checkpoint.pt")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an earlier run in --out as a whole, once the new one has finished "
                        "(files FlexiClip does not write are kept)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_threads_option(p)
    add_rig_options(p)


def config_from_args(args: argparse.Namespace):  # -> RunConfig
    """Map parsed options onto a fresh :class:`RunConfig`."""
    from flexiclip.train.config import RunConfig

    cfg = RunConfig(clipart=str(args.clipart), prompt=args.prompt, out=str(args.out), size=args.size,
                    frames=args.frames, fps=args.fps, seed=args.seed, device=args.device,
                    guidance=args.guidance, deformer=args.deformer, auto_rig=args.auto_rig,
                    posing_iterations=args.posing_iterations)
    if args.model is not None:
        cfg.model = args.model
    if args.motion is not None:
        cfg.motion, cfg.motion_cycles, cfg.motion_amplitude = args.motion, args.cycles, args.amplitude
        if args.guidance == "sds":
            cfg.guidance = "keyframes"
    cfg.trajectory.segments = args.segments
    for name in ("target", "keyframes", "keypoints", "skeleton", "layers", "rig"):
        value = getattr(args, name)
        setattr(cfg, name, None if value is None else str(value))
    if args.steps is not None:
        cfg.optim.steps = args.steps
    if args.lr is not None:
        cfg.optim.lr = args.lr
    if args.lr_temporal is not None:
        cfg.optim.lr_temporal = args.lr_temporal
    if args.flow_weight is not None:
        cfg.optim.flow_weight = args.flow_weight
    if args.checkpoint_every is not None:
        cfg.optim.checkpoint_every = args.checkpoint_every
    if args.hq_scale is not None:
        cfg.hq_scale = args.hq_scale
    if args.guidance_scale is not None:
        cfg.sds.guidance_scale = args.guidance_scale
    if args.train_size is not None:
        cfg.train_size = args.train_size or None
    if args.plateau_patience is not None:
        cfg.optim.plateau_patience = args.plateau_patience
    cfg.optim.use_flow = not args.no_flow
    cfg.temporal.enabled = not args.no_temporal
    cfg.augment.enabled = not args.no_augment
    cfg.max_svg_mb, cfg.max_path_commands = args.max_svg_mb, args.max_path_commands
    cfg.render.size = cfg.size
    return cfg


def run_animate(args: argparse.Namespace) -> int:
    """Run ``flexiclip animate``; returns the exit status."""
    from flexiclip.errors import InputError
    from flexiclip.train.config import load_config

    apply_threads(args.threads)
    out = Path(args.out)
    earlier = [m for m in RUN_MARKERS if (out / m).exists()]
    if args.resume:
        if not (out / "config.yaml").exists():
            raise InputError(f"--resume: {out} holds no run to resume (no config.yaml)")
        cfg = load_config(out / "config.yaml")
        cfg.out = str(out)  # the folder may have moved since
        if args.steps is not None:
            cfg.optim.steps = args.steps
        if args.hq_scale is not None:
            cfg.hq_scale = args.hq_scale
    else:
        if earlier and not args.overwrite:
            raise InputError(f"{out} already holds a run ({earlier[0]}); use --resume to continue it, "
                             "--overwrite to replace it, or another --out")
        cfg = config_from_args(args)
        if cfg.guidance == "sds" and not cfg.prompt.strip() and not cfg.motion:
            raise InputError("--prompt is required with --guidance sds")
    if cfg.model == "tiny-random" and cfg.guidance == "sds":
        print("flexiclip: note: --model tiny-random is a tiny random network; the motion it gives is "
              "meaningless (for tests and smoke runs)", file=sys.stderr)
    t0 = time.perf_counter()
    result = animate_into(out, cfg, replace=bool(earlier) and args.overwrite and not args.resume,
                          resume=args.resume, progress=not args.no_progress)
    print(f"{result.steps_done} steps in {time.perf_counter() - t0:.1f} s; wrote {out}/animation.gif, "
          f"animation.mp4{', animation.svg' if result.outputs.svg else ''}"
          f"{', animation.json' if result.outputs.lottie else ''}, contact_sheet.png")
    return 0


def animate_into(out: Path, cfg, replace: bool, **kwargs):  # -> AnimateResult
    """Run :func:`~flexiclip.train.animate.animate` into ``out``.

    With ``replace`` (``--overwrite`` of an earlier run) the new run is written beside
    ``out`` and swapped in only once it has finished
    (:func:`~flexiclip.train.run_files.staged_replacement`): an interrupted or failed
    run leaves the earlier one as it was, and none of its files survive beside the new one.
    """
    from flexiclip.train.animate import animate
    from flexiclip.train.run_files import clean_stale_staging, staged_replacement

    if not replace:
        clean_stale_staging(out)
        return animate(cfg, **kwargs)
    try:
        with staged_replacement(out) as staged:
            result = animate(cfg, out_dir=staged.path, **kwargs)
    except FlexiClipError as exc:
        raise type(exc)(f"{exc} (--overwrite: the new run was discarded; {out} still holds the earlier run)") from None
    if staged.carried:
        print(f"flexiclip: note: --overwrite kept {len(staged.carried)} file(s) FlexiClip does not write: "
              f"{', '.join(staged.carried)}", file=sys.stderr)
    return result
