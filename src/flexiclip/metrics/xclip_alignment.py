"""X-CLIP alignment: how well the animation matches the text prompt."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from flexiclip.metrics._arrays import ArrayLike, frames_to_uint8
from flexiclip.metrics.model_loading import PretrainedMetric, model_device_dtype
from flexiclip.metrics.tiny_models import tiny_xclip

DEFAULT_XCLIP = "microsoft/xclip-base-patch32"
"""Hub id of the X-CLIP model used by default."""


def uniform_frame_indices(num_frames: int, count: int) -> np.ndarray:
    """``count`` frame indices spread uniformly over ``0..num_frames−1``.

    Indices are ``round(linspace(0, N−1, count))``, so the first and last frames
    are always used; with fewer frames than ``count`` some frames repeat.

    Parameters
    ----------
    num_frames : int
        ``N ≥ 1`` frames available.
    count : int
        Frames the video model takes.

    Returns
    -------
    np.ndarray
        ``(count,)`` int64, non-decreasing.
    """
    if num_frames < 1 or count < 1:
        raise ValueError(f"need num_frames >= 1 and count >= 1, got {num_frames}, {count}")
    return np.rint(np.linspace(0, num_frames - 1, count)).astype(np.int64)


class XClipAlignment(PretrainedMetric):
    """X-CLIP video–text similarity of an animation with its prompt.

    The frames are sampled uniformly to the model's clip length (8 for X-CLIP
    base, see :func:`uniform_frame_indices`) and the score is the **cosine**
    of X-CLIP's L2-normalised video embedding and its (video-conditioned,
    prompt-generator) text embedding, i.e. ``logits_per_video /
    logit_scale.exp()``: unitless in ``[-1, 1]``, not the ×100 logit;
    **higher matches the prompt better**.

    Parameters
    ----------
    model : transformers.XCLIPModel
        Used on its own device and dtype, in ``eval`` mode.
    processor : transformers.XCLIPProcessor
        Its ``image_processor`` turns a list of frames into ``pixel_values``
        and its ``tokenizer`` tokenises the prompt.
    """

    default_model = DEFAULT_XCLIP
    model_kind = "X-CLIP"
    model_classes = ("XCLIPModel", "XCLIPProcessor")
    tiny_model = staticmethod(tiny_xclip)

    @property
    def num_frames(self) -> int:
        """Frames per clip the video tower expects (8 for X-CLIP base)."""
        return int(getattr(self.model.config.vision_config, "num_frames", 8))

    @torch.no_grad()
    def __call__(self, frames: ArrayLike, text: str) -> float:
        """X-CLIP cosine similarity of the animation with ``text``.

        Parameters
        ----------
        frames : array-like
            ``(N, H, W, 3)`` uint8 RGB frames (float in ``[0, 1]`` accepted).
        text : str
            The prompt; longer prompts are truncated to the text tower's
            maximum length.

        Returns
        -------
        float
            Cosine in ``[-1, 1]``; higher is better.

        Raises
        ------
        ValueError
            On wrongly shaped frames or an empty prompt.
        """
        if not isinstance(text, str) or not text.strip():
            raise ValueError("text must be a non-empty prompt string")
        arr = frames_to_uint8(frames)
        idx = uniform_frame_indices(arr.shape[0], self.num_frames)
        clip = [np.ascontiguousarray(arr[i]) for i in idx]
        device, dtype = model_device_dtype(self.model)
        pixels = self.processor.image_processor(clip, return_tensors="pt")["pixel_values"]
        if pixels.ndim == 4:  # an image processor returns (T, 3, H, W)
            pixels = pixels.unsqueeze(0)
        max_length = int(self.model.config.text_config.max_position_embeddings)
        tokens = self.processor.tokenizer(
            [text], padding=True, truncation=True, max_length=max_length, return_tensors="pt"
        )
        out = self.model(
            input_ids=tokens["input_ids"].to(device),
            attention_mask=tokens["attention_mask"].to(device),
            pixel_values=pixels.to(device, dtype),
        )
        video = out.video_embeds.float()  # (1, D), unit norm
        text_emb = out.text_embeds.float()  # (1, 1, D), unit norm
        video = video / video.norm(dim=-1, keepdim=True).clamp_min(1e-12)
        text_emb = text_emb / text_emb.norm(dim=-1, keepdim=True).clamp_min(1e-12)
        cosine = torch.einsum("bd,bkd->bk", video, text_emb)
        return float(cosine[0, 0].clamp(-1.0, 1.0))
