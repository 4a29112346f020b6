"""``flexiclip animate``: optimise an animation and write the run folder."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from typing import TYPE_CHECKING

from flexiclip.commands.options import add_background_option, add_rig_options, add_threads_option

if TYPE_CHECKING:
    from flexiclip.train.config import RunConfig
    from flexiclip.train.early_build import EarlyBuild

HELP = "optimise an animation for a prompt"
#: What ``run`` imports, loaded first by the console script (:func:`flexiclip.cli.preload_modules`).
PRELOAD = ("flexiclip.api",)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``flexiclip animate``: they map onto :class:`~flexiclip.train.config.RunConfig`
    (:mod:`flexiclip.train.options`), and ``flexiclip batch`` derives its job columns from them."""
    p.add_argument("clipart", type=Path, help="SVG, PNG, WebP or JPEG clipart")
    p.add_argument("--prompt", default="", help="text prompt (required for --guidance sds)")
    p.add_argument("--out", type=Path, required=True, help="run folder")
    p.add_argument("--frames", type=int, default=24, help="number of frames (default 24)")
    p.add_argument("--fps", type=int, default=10, help="playback frames per second (default 10)")
    p.add_argument("--size", type=int, default=256, help="canvas size in px (default 256)")
    p.add_argument("--steps", type=int, default=None, help="optimisation steps (default 700)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--guidance", default=None, choices=["sds", "target", "keyframes"],
                   help="the prior (default: keyframes with --keyframes or --motion, target with --target, else sds)")
    p.add_argument("--model", default=None, help="text-to-video hub id, local folder, or tiny-random")
    p.add_argument("--target", type=Path, help="target video (GIF/MP4) or folder of frames (implies --guidance target)")
    p.add_argument("--keyframes", type=Path, help="keyframes JSON (implies --guidance keyframes)")
    p.add_argument("--motion", default=None, metavar="NAME|FILE",
                   help="built-in motion or bundled clip (see `flexiclip motions`), or a motion file: BVH, OpenPose "
                        "JSON folder, COCO or MediaPipe JSON (docs/motion.md); implies keyframes guidance")
    p.add_argument("--motion-range", default=None, metavar="START:END",
                   help="seconds of the motion file to use (default: the whole clip, resampled onto --frames)")
    p.add_argument("--retarget", default=None, metavar="FILE",
                   help="retarget file (YAML/JSON) overriding the joint mapping and planes of a motion file; "
                        "each run writes its own as retarget.json")
    p.add_argument("--cycles", type=float, default=1.0, help="repetitions of the built-in motion (default 1)")
    p.add_argument("--amplitude", type=float, default=1.0, help="size of the built-in motion (default 1)")
    p.add_argument("--part", default=None, metavar="PART",
                   help="the body part a built-in motion moves, e.g. 'left arm', 'tail' (default: the motion's own "
                        "choice; `flexiclip prepare` lists the parts)")
    p.add_argument("--no-motion-fit", action="store_true",
                   help="keep the built-in motion's first choice of part and amplitude even where a preview shows "
                        "it would break the drawing (by default another part or a lower amplitude is used, and said)")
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
                   help="λ of L_SDS + λ·L_flow (default 15, the paper; see benchmarks/README.md and "
                        "python -m benchmarks.studies.temporal_study)")
    p.add_argument("--guidance-scale", type=float, default=None, help="classifier-free guidance scale (default 50)")
    p.add_argument("--checkpoint-every", type=int, default=None, help="steps between checkpoints (default 50)")
    p.add_argument("--train-size", type=int, default=None,
                   help="optimise offline priors at most at this size, export at --size (default 128; 0 = --size)")
    p.add_argument("--plateau-patience", type=int, default=None,
                   help="stop early after N steps without 1%% gain of the loss (default: 6 offline, "
                        "40 for --guidance sds; 0 = never)")
    p.add_argument("--hq-scale", type=int, default=None,
                   help="also write animation_hq.mp4 from vector frames at N× size (default 0: none)")
    add_background_option(p)
    p.add_argument("--fit", action="store_true",
                   help="crop and scale the canvas to the clip's extent over all frames (a 5%% margin); "
                        "--size is the output size")
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    p.add_argument("--resume", action="store_true", help="continue the run in --out from checkpoint.pt")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an earlier run in --out as a whole, once the new one has finished "
                        "(files FlexiClip does not write are kept)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_threads_option(p)
    add_rig_options(p)


def note_kept(kept: list[str]) -> None:
    """The note on stderr naming the earlier run's user files that ``--overwrite`` kept."""
    if kept:
        print(f"flexiclip: note: --overwrite kept {len(kept)} file(s) FlexiClip does not write: "
              f"{', '.join(kept)}", file=sys.stderr)


def offline_prompt(args: argparse.Namespace, cfg: RunConfig) -> None:
    """With ``--prompt`` but neither ``--model`` nor a GPU, the prompt picks a library motion
    (:func:`~flexiclip.mocap.prompt_match.match_prompt`) and says so in one line; changes ``cfg``."""
    import torch

    if (args.model is not None or cfg.guidance != "sds" or cfg.motion or cfg.keyframes or cfg.target
            or not cfg.prompt.strip() or cfg.device == "cuda" or torch.cuda.is_available()):
        return
    from flexiclip.mocap.prompt_match import fitting_library, match_prompt
    from flexiclip.rig.body_labels import body_of
    from flexiclip.train.components import load_clipart_for

    clipart = load_clipart_for(cfg)  # bad input fails here, as it would in the run
    cfg.motion, words = match_prompt(cfg.prompt, fitting_library(body_of(clipart.rig, mask=clipart.alpha > 0.5,
                                                                         size=clipart.size)))
    why = f"matched {', '.join(repr(w) for w in words)}" if words else "no motion word matched"
    print(f"flexiclip: note: no text-to-video model here (no --model, no GPU): the prompt picks --motion "
          f"{cfg.motion} ({why}); choose another with --motion NAME|FILE (see `flexiclip motions`)",
          file=sys.stderr)


def start_early(args: argparse.Namespace) -> EarlyBuild | None:
    """Fork the helper process and have it load and mesh the clipart while torch is imported
    (:mod:`flexiclip.train.early_build`); a resumed run reads its options from its folder, so
    its helper only writes."""
    from flexiclip.train.early_build import EarlyBuild

    return EarlyBuild.start(vars(args), build=not args.resume)


def run(args: argparse.Namespace, early: EarlyBuild | None = None) -> int:
    """Run ``flexiclip animate``; returns the exit status (``early``: :func:`start_early`'s)."""
    from flexiclip.api import animate, resume_config
    from flexiclip.hardware import apply_threads
    from flexiclip.train.config import RunConfig

    apply_threads(args.threads)
    if args.resume:
        cfg = resume_config(args.out, steps=args.steps, hq_scale=args.hq_scale)
    else:
        cfg = RunConfig.from_options(vars(args))
        offline_prompt(args, cfg)
    if cfg.model == "tiny-random" and cfg.guidance == "sds":
        print("flexiclip: note: --model tiny-random is a tiny random network; the motion it gives is "
              "meaningless (for tests and smoke runs)", file=sys.stderr)
    t0 = time.perf_counter()
    result = animate(cfg, replace=args.overwrite, resume=args.resume, progress=not args.no_progress, early=early)
    note_kept(result.kept_files)
    if result.rig:
        print(result.rig)
    print(result.summary(time.perf_counter() - t0))
    return 0
