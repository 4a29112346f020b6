"""Loading a diffusers text-to-video stack (ModelScope / ZeroScope layout).

A checkpoint is a diffusers pipeline folder (or hub id) with the subfolders
``unet/`` (``UNet3DConditionModel``), ``vae/`` (``AutoencoderKL``), ``text_encoder/``
(``CLIPTextModel``), ``tokenizer/`` (``CLIPTokenizer``) and ``scheduler/``. The parts are
loaded one by one (no pipeline object, whose class is deprecated in diffusers), so any
checkpoint with this layout works: ``ali-vilab/text-to-video-ms-1.7b``,
``cerspense/zeroscope_v2_576w``, or a folder written by
:func:`flexiclip.guidance.sds.tiny.save_text_to_video_components`.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any

import torch

from flexiclip.errors import ModelNotFoundError
from flexiclip.guidance.sds.components import COMPONENTS, MODELS, resolve_dtype, text_to_video_components, vae_dtype_for

logger = logging.getLogger(__name__)

#: Default video prior (the paper's): ModelScope text-to-video, 1.7 B parameters.
DEFAULT_TEXT_TO_VIDEO_MODEL = "ali-vilab/text-to-video-ms-1.7b"
#: Name that selects the in-code tiny random stack (tests, offline smoke runs).
TINY_RANDOM = "tiny-random"


def _hub_offline() -> bool:
    """Whether ``HF_HUB_OFFLINE`` asks for cached files only (read at call time)."""
    return os.environ.get("HF_HUB_OFFLINE", "").strip().upper() in {"1", "ON", "YES", "TRUE"}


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
        Weight file variant to load (e.g. ``"fp16"``), as in diffusers; ``None``
        (default) asks for ``"fp16"`` when ``dtype`` is float16 (half the download).
        A component without the variant's files is loaded from its plain files.
        The VAE is loaded in :func:`vae_dtype_for` ``(dtype)``.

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
        from flexiclip.guidance.sds.tiny import tiny_text_to_video_components

        components = tiny_text_to_video_components(seed=0)
        if torch_dtype != torch.float32:
            for key in MODELS:
                components[key].to(dtype=vae_dtype_for(torch_dtype) if key == "vae" else torch_dtype)
    else:
        if variant is None and torch_dtype == torch.float16:
            variant = "fp16"
        components = _load_from_pretrained(model, torch_dtype, variant)
    for key in MODELS:  # frozen already (text_to_video_components)
        components[key].to(device=device)
    return components


def _with_variant(load: Any, source: str, subfolder: str, variant: str | None, **kwargs: Any) -> Any:
    """``load(source, subfolder=…, variant=variant)``, else without the variant if its files are missing."""
    if variant is not None:
        try:
            return load(source, subfolder=subfolder, variant=variant, **kwargs)
        except (OSError, ValueError) as error:
            logger.info("%s: no %s weights (%s); loading the plain files", subfolder, variant,
                        str(error).splitlines()[0] if str(error) else type(error).__name__)
    return load(source, subfolder=subfolder, **kwargs)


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
        missing = [name for name in COMPONENTS if not (folder / name).is_dir()]
        if missing:
            raise _not_found(model, f"folder lacks {', '.join(missing)}/")
        source, local_only = str(folder), True
    else:
        source, local_only = model, _hub_offline()
    kwargs: dict[str, Any] = {"local_files_only": local_only}
    try:
        unet = _with_variant(UNet3DConditionModel.from_pretrained, source, "unet", variant,
                             torch_dtype=dtype, **kwargs)
        vae = _with_variant(AutoencoderKL.from_pretrained, source, "vae", variant,
                            torch_dtype=vae_dtype_for(dtype), **kwargs)
        text_encoder = _with_variant(CLIPTextModel.from_pretrained, source, "text_encoder", variant,
                                     dtype=dtype, **kwargs)
        tokenizer = CLIPTokenizer.from_pretrained(source, subfolder="tokenizer", **kwargs)
        scheduler = _load_scheduler(source, local_only)
    except (OSError, HFValidationError, json.JSONDecodeError) as error:
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise _not_found(model, reason, hub_id=None if folder.is_dir() else model) from error
    logger.info("loaded text-to-video model %s (%s)", model, dtype)
    return text_to_video_components(unet, vae, text_encoder, tokenizer, scheduler)
