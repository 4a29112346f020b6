"""CLIP identity: how much each frame still looks like the input clipart."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from flexiclip.hardware import resolve_device
from flexiclip.metrics._arrays import ArrayLike, frames_to_uint8, to_numpy
from flexiclip.metrics.model_loading import (
    load_pretrained,
    model_device_dtype,
    pooled,
)

DEFAULT_CLIP = "openai/clip-vit-base-patch32"
"""Hub id of the CLIP model used by default."""


class ClipIdentity:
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

    def __init__(self, model: Any, processor: Any, batch_size: int = 16) -> None:
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        self.model = model.eval()
        self.processor = processor
        self.batch_size = int(batch_size)

    @classmethod
    def from_pretrained(
        cls, name_or_path: str = DEFAULT_CLIP, device: str | torch.device = "cpu"
    ) -> ClipIdentity:
        """Load a CLIP model and processor from a hub id or a local folder.

        Parameters
        ----------
        name_or_path : str
            Hub id (default ``openai/clip-vit-base-patch32``) or a folder written
            by ``save_pretrained``. With ``HF_HUB_OFFLINE=1`` only local files
            and the cache are used.
        device : str or torch.device
            ``"cpu"``, ``"cuda"``, ... or ``"auto"``.

        Returns
        -------
        ClipIdentity

        Raises
        ------
        flexiclip.errors.ModelNotFoundError
            When the weights cannot be found; the message says how to get them.
        """
        from transformers import CLIPModel, CLIPProcessor

        model, processor = load_pretrained(
            CLIPModel, CLIPProcessor, name_or_path, "CLIP", resolve_device(device)
        )
        return cls(model, processor)

    @classmethod
    def from_spec(cls, spec: str, device: str | torch.device = "cpu") -> ClipIdentity:
        """Command-line form: ``tiny`` / ``tiny-random`` or a hub id / folder.

        Parameters
        ----------
        spec : str
            ``tiny`` (or ``tiny-random``) for :func:`tiny_clip` with seed 0,
            anything else for :meth:`from_pretrained`.
        device : str or torch.device

        Returns
        -------
        ClipIdentity
        """
        from flexiclip.metrics.tiny_models import TINY_NAMES, tiny_clip

        if spec in TINY_NAMES:
            model, processor = tiny_clip()
            return cls(model.to(resolve_device(device)), processor)
        return cls.from_pretrained(spec, device=device)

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
