"""Real-size text-to-video check without downloading weights (prints JSON).

1. Writes a diffusers folder with ModelScope text-to-video-ms-1.7b's architecture and
   random weights (float32): ``UNet3DConditionModel`` (blocks 320/640/1280/1280, head
   dim 64, cross-attention 1024: 1.41 B parameters), the Stable Diffusion VAE
   (128/256/512/512), a 23-layer, 1024-wide CLIP text encoder, and a DDIM
   scaled-linear scheduler (the byte-level tokenizer of the tiny stack: the prompt's
   token ids do not matter for random weights).
2. Runs ``flexiclip animate --guidance sds --model FOLDER`` on Pip with the
   defaults (24 frames at 256², SDS + flow loss) for ``--steps`` steps, and reports
   its wall time, seconds per step (from ``log.jsonl``) and peak RSS.

Usage::

    python -m benchmarks.speed.real_size [--folder /tmp/flexiclip-real-size] [--steps 1]
        [--threads 1] [--device auto] [--write-only] [--stages]

The folder is written once (about 7.4 GB) and reused; it must lie outside the
repository. ``--stages`` runs one step of the same command's configuration in this
process instead and reports seconds and peak memory per stage (motion, render, encode,
unet, backward; peak RSS after each stage on the CPU, peak allocated memory on CUDA),
with the stage timer of :mod:`benchmarks._lib.timing` (as ``benchmarks.speed.step``).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks._lib.paths import REPO
from benchmarks._lib.report import print_json
from benchmarks._lib.timing import StageTimer, peak_rss_gb, staged_step


def real_size_components() -> dict:
    """ModelScope text-to-video-ms-1.7b's architecture with random float32 weights."""
    import torch
    from diffusers import AutoencoderKL, DDIMScheduler, UNet3DConditionModel
    from transformers import CLIPTextConfig, CLIPTextModel

    from flexiclip.guidance.sds.tiny import tiny_clip_tokenizer

    tokenizer = tiny_clip_tokenizer()
    torch.manual_seed(0)
    unet = UNet3DConditionModel(
        sample_size=32, in_channels=4, out_channels=4, layers_per_block=2,
        down_block_types=("CrossAttnDownBlock3D", "CrossAttnDownBlock3D", "CrossAttnDownBlock3D", "DownBlock3D"),
        up_block_types=("UpBlock3D", "CrossAttnUpBlock3D", "CrossAttnUpBlock3D", "CrossAttnUpBlock3D"),
        block_out_channels=(320, 640, 1280, 1280), cross_attention_dim=1024, attention_head_dim=64,
        norm_num_groups=32, norm_eps=1e-5, act_fn="silu", downsample_padding=1,
    )
    vae = AutoencoderKL(
        in_channels=3, out_channels=3, latent_channels=4, layers_per_block=2, sample_size=256,
        down_block_types=("DownEncoderBlock2D",) * 4, up_block_types=("UpDecoderBlock2D",) * 4,
        block_out_channels=(128, 256, 512, 512), norm_num_groups=32, scaling_factor=0.18215,
    )
    text_encoder = CLIPTextModel(CLIPTextConfig(
        vocab_size=49408, hidden_size=1024, intermediate_size=4096, projection_dim=512, num_hidden_layers=23,
        num_attention_heads=16, max_position_embeddings=77, hidden_act="gelu",
        bos_token_id=tokenizer.bos_token_id, eos_token_id=tokenizer.eos_token_id,
        pad_token_id=tokenizer.pad_token_id,
    ))
    scheduler = DDIMScheduler(num_train_timesteps=1000, beta_start=0.00085, beta_end=0.012,
                              beta_schedule="scaled_linear", clip_sample=False, set_alpha_to_one=False,
                              prediction_type="epsilon")
    return {"unet": unet, "vae": vae, "text_encoder": text_encoder, "tokenizer": tokenizer, "scheduler": scheduler}


def write_folder(folder: Path) -> dict:
    """Write the real-size folder (once; an existing complete folder is reused)."""
    marker = folder / ".complete"
    if marker.exists():
        return json.loads(marker.read_text())
    from flexiclip.guidance.sds.tiny import save_text_to_video_components

    t0 = time.perf_counter()
    parts = real_size_components()
    params = {k: sum(p.numel() for p in parts[k].parameters()) for k in ("unet", "vae", "text_encoder")}
    save_text_to_video_components(parts, folder)
    info = {"parameters": params, "write_seconds": round(time.perf_counter() - t0, 1)}
    marker.write_text(json.dumps(info))
    return info


def animate_arguments(folder: Path, out: str, steps: int, threads: int, device: str) -> list[str]:
    """``flexiclip animate`` arguments of the real-size run (the defaults, SDS + flow)."""
    return ["animate", str(REPO / "src/flexiclip/examples/pip.svg"), "--guidance", "sds", "--model", str(folder),
            "--prompt", "a boy cheers", "--out", out, "--overwrite", "--steps", str(steps),
            "--threads", str(threads), "--device", device, "--no-progress"]


def staged_step_row(folder: Path, threads: int, device: str) -> dict:
    """One step of the real-size run in this process, timed per stage."""
    import torch


    from flexiclip.commands.animate import add_arguments
    from flexiclip.train.components import build_components
    from flexiclip.train.config import RunConfig
    from flexiclip.train.trainer import Trainer

    torch.set_num_threads(threads)
    with tempfile.TemporaryDirectory() as run:
        parser = argparse.ArgumentParser()
        add_arguments(parser)
        argv = animate_arguments(folder, run, 1, threads, device)[1:]  # without the word "animate"
        cfg = RunConfig.from_options(vars(parser.parse_args(argv))).resolve()
        t0 = time.perf_counter()
        comps = build_components(cfg)
        build = time.perf_counter() - t0
        trainer = Trainer(cfg, comps, Path(run))
        timer = StageTimer(comps.device)
        timer.wrap(comps, "motion", "motion")
        timer.wrap(comps, "renderer", "render")
        timer.wrap(comps.guidance, "encode", "encode")
        timer.wrap(comps.guidance, "predict_noise", "unet")
        t0 = time.perf_counter()
        staged_step(trainer, timer)
        step = time.perf_counter() - t0
    return {"build_seconds": round(build, 1), "step_seconds": round(step, 1),
            "stages_seconds": {k: round(v, 2) for k, v in timer.seconds.items()},
            "stages_peak_memory_gb": {k: round(v, 2) for k, v in timer.peak_gb.items()},
            "peak_rss_gb": round(peak_rss_gb(), 2), "device": str(comps.device), "threads": threads}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--folder", type=Path, default=Path(tempfile.gettempdir()) / "flexiclip-real-size")
    ap.add_argument("--steps", type=int, default=1)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--device", default="auto")
    ap.add_argument("--write-only", action="store_true", help="only write the model folder")
    ap.add_argument("--stages", action="store_true", help="one step in this process, timed per stage")
    args = ap.parse_args()
    folder = args.folder.expanduser().resolve()
    if folder == REPO or REPO in folder.parents:
        sys.exit(f"error: write the real-size folder outside the repository (got {folder})")
    result: dict = {"folder": str(folder), "model": write_folder(folder)}
    if args.stages:
        result.update(staged_step_row(folder, args.threads, args.device))
    elif not args.write_only:
        with tempfile.TemporaryDirectory() as run:
            cmd = [sys.executable, "-m", "flexiclip.cli",
                   *animate_arguments(folder, run, args.steps, args.threads, args.device)]
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, capture_output=True, text=True)
            wall = time.perf_counter() - t0
            log = Path(run) / "log.jsonl"
            steps = [json.loads(x) for x in log.read_text().splitlines()] if log.exists() else []
        result.update({
            "returncode": proc.returncode, "wall_seconds": round(wall, 1),
            "seconds_per_step": [round(s["seconds"], 1) for s in steps],
            "peak_rss_gb": round(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1e6, 2),
            "threads": args.threads,
        })
        if proc.returncode:
            result["stderr_tail"] = proc.stderr[-2000:]
    print_json(result)


if __name__ == "__main__":
    main()
