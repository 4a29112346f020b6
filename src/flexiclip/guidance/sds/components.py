"""The five parts of a diffusers text-to-video stack, their dtypes, and freezing them.

A stack is a dict with the keys :data:`COMPONENTS`: ``unet``
(``UNet3DConditionModel``), ``vae`` (``AutoencoderKL``), ``text_encoder``
(``CLIPTextModel``), ``tokenizer`` (``CLIPTokenizer``) and ``scheduler``. Shared by
:mod:`~flexiclip.guidance.sds.loading` (from a folder or hub id),
:mod:`~flexiclip.guidance.sds.tiny` (built in code) and
:mod:`~flexiclip.guidance.sds.video_sds` (the guidance); it imports neither
diffusers nor transformers.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import torch

#: Keys of a stack, which are also the subfolders of a diffusers pipeline folder.
COMPONENTS = ("unet", "vae", "text_encoder", "tokenizer", "scheduler")
#: The parts that are ``torch`` modules (frozen, moved, cast).
MODELS = ("unet", "vae", "text_encoder")


def text_to_video_components(unet: Any, vae: Any, text_encoder: Any, tokenizer: Any, scheduler: Any) -> dict[str, Any]:
    """The stack dict (keys :data:`COMPONENTS`) with its models frozen (see :func:`freeze`)."""
    freeze((unet, vae, text_encoder))
    return dict(zip(COMPONENTS, (unet, vae, text_encoder, tokenizer, scheduler)))


def freeze(models: Iterable[torch.nn.Module]) -> None:
    """Put ``models`` in eval mode with ``requires_grad=False`` (in place)."""
    for model in models:
        model.eval()
        model.requires_grad_(False)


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


def vae_dtype_for(weights_dtype: torch.dtype) -> torch.dtype:
    """The VAE's dtype when the UNet and text encoder run in ``weights_dtype``.

    float16 becomes float32: the SDS gradient reaches the pixels through the VAE's
    backward, and with ``reduction="mean"`` it is about ``2·10⁻⁶·g`` on the latents,
    below float16's smallest normal number (6·10⁻⁵), so an fp16 VAE would flush
    most of it to zero. bfloat16 (float32's exponent range) and float32 are kept.
    """
    return torch.float32 if weights_dtype == torch.float16 else weights_dtype
