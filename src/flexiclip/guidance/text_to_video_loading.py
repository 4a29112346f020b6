"""Loading a diffusers text-to-video stack (ModelScope / ZeroScope layout).

A checkpoint is a diffusers pipeline folder (or hub id) with the subfolders
``unet/`` (``UNet3DConditionModel``), ``vae/`` (``AutoencoderKL``), ``text_encoder/``
(``CLIPTextModel``), ``tokenizer/`` (``CLIPTokenizer``) and ``scheduler/``. The parts are
loaded one by one (no pipeline object, whose class is deprecated in diffusers), so any
checkpoint with this layout works: ``ali-vilab/text-to-video-ms-1.7b``,
``cerspense/zeroscope_v2_576w``, or a folder written by
:func:`flexiclip.guidance.tiny_text_to_video.save_text_to_video_components`.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any

import torch

from flexiclip.errors import ModelNotFoundError

logger = logging.getLogger(__name__)

#: Default video prior (the paper's): ModelScope text-to-video, 1.7 B parameters.
DEFAULT_TEXT_TO_VIDEO_MODEL = "ali-vilab/text-to-video-ms-1.7b"
#: Name that selects the in-code tiny random stack (tests, offline smoke runs).
TINY_RANDOM = "tiny-random"

_SUBFOLDERS = ("unet", "vae", "text_encoder", "tokenizer", "scheduler")


def _hub_offline() -> bool:
    """Whether ``HF_HUB_OFFLINE`` asks for cached files only (read at call time)."""
    return os.environ.get("HF_HUB_OFFLINE", "").strip().upper() in {"1", "ON", "YES", "TRUE"}


def resolve_dtype(dtype: torch.dtype | str) -> torch.dtype:
    """``torch.float16`` or ``"float16"`` / ``"fp16"`` / ``"bf16"`` → ``torch.dtype``."""
    if isinstance(dtype, torch.dtype):
        return dtype
    aliases = {"fp16": "float16", "half": "float16", "bf16": "bfloat16", "fp32": "float32"}
    name = aliases.get(dtype, dtype)
    value = getattr(torch, name, None)
    if not isinstance(value, torch.dtype):
        raise ValueError(f"unknown dtype {dtype!r}; use float32, float16 or bfloat16")
    return value


def _not_found(model: str, reason: str, hub_id: str | None = None) -> ModelNotFoundError:
    """The one-line error for missing weights (``hub_id``: what to download)."""
    reason = " ".join(reason.split())[:160].rstrip(".")
    download = hub_id or DEFAULT_TEXT_TO_VIDEO_MODEL
    return ModelNotFoundError(
        f"text-to-video model '{model}' not available ({reason}); on a connected machine run "
        f"`huggingface-cli download {download} --local-dir FOLDER`, then pass --model FOLDER "
        "(or --model tiny-random for a smoke test)"
    )


def _load_scheduler(source: str, local_files_only: bool) -> Any:
    """The scheduler class named in ``scheduler_config.json`` (DDPM if it lacks SDS needs)."""
    import diffusers
    from diffusers import DDPMScheduler

    config = DDPMScheduler.load_config(source, subfolder="scheduler", local_files_only=local_files_only)
    cls = getattr(diffusers, str(config.get("_class_name", "DDPMScheduler")), None)
    if cls is None or not hasattr(cls, "add_noise"):
        cls = DDPMScheduler
    scheduler = cls.from_config(config)
    if not hasattr(scheduler, "alphas_cumprod"):
        scheduler = DDPMScheduler.from_config(config)
    return scheduler


def load_text_to_video_components(
    model: str = DEFAULT_TEXT_TO_VIDEO_MODEL,
    device: torch.device | str = "cpu",
    dtype: torch.dtype | str = torch.float32,
    variant: str | None = None,
) -> dict[str, Any]:
    """Load ``unet, vae, text_encoder, tokenizer, scheduler`` for video SDS.

    Parameters
    ----------
    model:
        A hub id (``"ali-vilab/text-to-video-ms-1.7b"``, ZeroScope ids), a local
        pipeline folder, or ``"tiny-random"`` for the in-code tiny stack. With
        ``HF_HUB_OFFLINE=1`` hub ids are only looked up in the local cache.
    device:
        Where the models go.
    dtype:
        Weight dtype of the models (``torch.float16`` / ``"bfloat16"`` on CUDA).
    variant:
        Weight file variant to load (e.g. ``"fp16"``), as in diffusers.

    Returns
    -------
    dict
        Keys ``unet, vae, text_encoder, tokenizer, scheduler``; the models are in eval
        mode with ``requires_grad=False``.

    Raises
    ------
    ModelNotFoundError
        The folder or hub id cannot be found / has no weights (one-line message
        saying how to download it).
    """
    torch_dtype = resolve_dtype(dtype)
    if model == TINY_RANDOM:
        from flexiclip.guidance.tiny_text_to_video import tiny_text_to_video_components

        components = tiny_text_to_video_components(seed=0)
        if torch_dtype != torch.float32:
            for key in ("unet", "vae", "text_encoder"):
                components[key].to(dtype=torch_dtype)
    else:
        components = _load_from_pretrained(model, torch_dtype, variant)
    for key in ("unet", "vae", "text_encoder"):
        module = components[key]
        module.to(device=device)
        module.eval()
        module.requires_grad_(False)
    return components


def _load_from_pretrained(model: str, dtype: torch.dtype, variant: str | None) -> dict[str, Any]:
    """Load every part from a folder or hub id; map lookup failures to ModelNotFoundError."""
    from diffusers import AutoencoderKL, UNet3DConditionModel
    from huggingface_hub.errors import HFValidationError
    from transformers import CLIPTextModel, CLIPTokenizer

    folder = Path(model).expanduser()
    looks_like_path = model.startswith((".", "/", "~")) or model.count("/") > 1 or folder.exists()
    if looks_like_path and not folder.is_dir():
        raise _not_found(model, "no such folder")
    if folder.is_dir():
        missing = [name for name in _SUBFOLDERS if not (folder / name).is_dir()]
        if missing:
            raise _not_found(model, f"folder lacks {', '.join(missing)}/")
        source, local_only = str(folder), True
    else:
        source, local_only = model, _hub_offline()
    kwargs: dict[str, Any] = {"local_files_only": local_only}
    try:
        unet = UNet3DConditionModel.from_pretrained(
            source, subfolder="unet", torch_dtype=dtype, variant=variant, **kwargs
        )
        vae = AutoencoderKL.from_pretrained(source, subfolder="vae", torch_dtype=dtype, variant=variant, **kwargs)
        text_encoder = CLIPTextModel.from_pretrained(
            source, subfolder="text_encoder", dtype=dtype, variant=variant, **kwargs
        )
        tokenizer = CLIPTokenizer.from_pretrained(source, subfolder="tokenizer", **kwargs)
        scheduler = _load_scheduler(source, local_only)
    except (OSError, HFValidationError, json.JSONDecodeError) as error:
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise _not_found(model, reason, hub_id=None if folder.is_dir() else model) from error
    logger.info("loaded text-to-video model %s (%s)", model, dtype)
    return {
        "unet": unet,
        "vae": vae,
        "text_encoder": text_encoder,
        "tokenizer": tokenizer,
        "scheduler": scheduler,
    }
