"""CLIP identity: how much each frame still looks like the input clipart."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from flexiclip.metrics._arrays import ArrayLike, frames_to_uint8, to_numpy
from flexiclip.metrics.model_loading import PretrainedMetric, model_device_dtype, pooled
from flexiclip.metrics.tiny_models import tiny_clip

DEFAULT_CLIP = "openai/clip-vit-base-patch32"
"""Hub id of the CLIP model used by default."""


class ClipIdentity(PretrainedMetric):
    """Mean CLIP image-embedding cosine similarity of frames with a reference.

    ``CLIP = mean_t cos(E(X_t), E(R))`` where ``E`` is the CLIP image embedding
    (projected ``pooler_output``) and ``R`` the input clipart. Unitless in
    ``[-1, 1]``; **higher keeps the identity better** (1 when every frame is
    the reference image).

    Parameters
    ----------
    model : transformers.CLIPModel
        Any CLIP-like model with ``get_image_features(pixel_values=...)``; it is
        used on its own device and dtype and switched to ``eval`` mode.
    processor : transformers.CLIPProcessor or image processor
        Turns a list of ``(H, W, 3)`` uint8 images into ``pixel_values``; a
        processor's ``image_processor`` is used when it has one.
    batch_size : int
        Frames embedded per forward pass (bounds memory).
    """

    default_model = DEFAULT_CLIP
    model_kind = "CLIP"
    model_classes = ("CLIPModel", "CLIPProcessor")
    tiny_model = staticmethod(tiny_clip)

    def __init__(self, model: Any, processor: Any, batch_size: int = 16) -> None:
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        super().__init__(model, processor)
        self.batch_size = int(batch_size)

    @torch.no_grad()
    def embed(self, images: ArrayLike) -> torch.Tensor:
        """L2-normalised CLIP image embeddings.

        Parameters
        ----------
        images : array-like
            ``(N, H, W, 3)`` uint8 (or float in ``[0, 1]``) RGB images.

        Returns
        -------
        torch.Tensor
            ``(N, D)`` float32 unit vectors on the CPU.
        """
        arr = frames_to_uint8(images, "images")
        image_processor = getattr(self.processor, "image_processor", self.processor)
        device, dtype = model_device_dtype(self.model)
        chunks = []
        for start in range(0, arr.shape[0], self.batch_size):
            batch = [np.ascontiguousarray(im) for im in arr[start : start + self.batch_size]]
            pixels = image_processor(batch, return_tensors="pt")["pixel_values"]
            emb = pooled(self.model.get_image_features(pixel_values=pixels.to(device, dtype)))
            chunks.append(emb.float().cpu())
        emb = torch.cat(chunks, dim=0)
        return emb / emb.norm(dim=-1, keepdim=True).clamp_min(1e-12)

    def __call__(self, frames: ArrayLike, reference: ArrayLike) -> float:
        """CLIP identity of ``frames`` with ``reference``.

        Parameters
        ----------
        frames : array-like
            ``(N, H, W, 3)`` uint8 RGB frames (float in ``[0, 1]`` accepted).
        reference : array-like
            ``(H', W', 3)`` uint8 RGB reference (the input clipart); its size
            may differ from the frames' (the processor resizes both).

        Returns
        -------
        float
            Mean cosine similarity in ``[-1, 1]``; higher is better.

        Raises
        ------
        ValueError
            On wrongly shaped inputs.
        """
        ref = to_numpy(reference)
        if ref.ndim != 3 or ref.shape[-1] != 3:
            raise ValueError(f"reference must have shape (H, W, 3), got {ref.shape}")
        frame_emb = self.embed(frames)
        ref_emb = self.embed(ref[None])
        return float((frame_emb @ ref_emb[0]).mean())
