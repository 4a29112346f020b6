"""Encoding a video with the VAE within memory: frame chunks and activation checkpointing.

The VAE encoder's activations kept for backward dominate the memory of a video
SDS step (24 frames of 256² at once need more than 18 GB in float32). The frames
are therefore encoded ``chunk`` at a time and, when the activations of all frames
would not fit (always on the CPU, see :func:`use_vae_checkpoint`), each chunk is
recomputed in the backward pass instead of stored. Neither changes the result:
the latents and their gradients are those of one encode of all frames.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor
from torch.utils.checkpoint import checkpoint


def vae_activation_bytes(vae: Any, frames: int, height: int, width: int, dtype: torch.dtype) -> int:
    """Rough size of the VAE encoder activations kept for backward for ``frames`` frames.

    Per down block ``i`` (channels ``c_i``, resolution ``(H/2^i)·(W/2^i)``) each of its
    ResNet layers keeps about 8 tensors of the block's size (norms, activations,
    convolution inputs); the mid block counts as one more block at the lowest level.
    Calibrated on the SD VAE (within 2x of autograd's saved tensors).
    """
    channels = list(getattr(vae.config, "block_out_channels", (128, 256, 512, 512)))
    layers = int(getattr(vae.config, "layers_per_block", 2))
    elems = 0
    for i, c in enumerate(channels + channels[-1:]):
        level = min(i, len(channels) - 1)
        elems += 8 * (layers + 1) * c * (height >> level) * (width >> level)
    return int(elems * frames * torch.finfo(dtype).bits // 8)


def use_vae_checkpoint(device: torch.device, needed_bytes: int, free_bytes: int | None) -> bool:
    """Checkpoint the VAE? Always on the CPU; on a GPU when ``needed > free / 2``."""
    if device.type == "cpu" or free_bytes is None:
        return True
    return needed_bytes > free_bytes // 2


def checkpoint_vae(vae: Any, frames: Tensor, setting: bool | None) -> bool:
    """``setting``, or :func:`use_vae_checkpoint` for ``frames`` ``(N,3,H,W)`` when it is ``None``."""
    if setting is not None:
        return bool(setting)
    free = torch.cuda.mem_get_info(frames.device)[0] if frames.device.type == "cuda" else None
    needed = vae_activation_bytes(vae, frames.shape[0], frames.shape[-2], frames.shape[-1], vae.dtype)
    return use_vae_checkpoint(frames.device, needed, free)


def encode_frames(vae: Any, frames: Tensor, chunk: int | None = None, checkpointing: bool | None = None) -> Tensor:
    """Scaled VAE posterior means of ``frames``, differentiable w.r.t. them.

    Parameters
    ----------
    vae:
        ``AutoencoderKL``-like with ``encode(x).latent_dist.mean``, ``dtype`` and
        ``config.scaling_factor``.
    frames:
        ``(N, 3, H, W)`` VAE input in ``[−1, 1]``.
    chunk:
        Frames per VAE call; ``None``: 2 on the CPU, 4 on a GPU.
    checkpointing:
        Recompute each chunk in backward (see :func:`checkpoint_vae`; ``None`` decides
        from the memory). Only used when ``frames`` carries a gradient.

    Returns
    -------
    Tensor
        ``(N, C, h, w)`` float32 latents times ``vae.config.scaling_factor``.
    """

    def encode(part: Tensor) -> Tensor:
        return vae.encode(part.to(vae.dtype)).latent_dist.mean.float()

    chunk_size = chunk or (2 if frames.device.type == "cpu" else 4)
    grad = torch.is_grad_enabled() and frames.requires_grad
    use_checkpoint = grad and checkpoint_vae(vae, frames, checkpointing)
    chunks = []
    for part in frames.split(chunk_size):
        if use_checkpoint:
            chunks.append(checkpoint(encode, part, use_reentrant=False))
        else:
            chunks.append(encode(part))
    return torch.cat(chunks) * float(vae.config.scaling_factor)
