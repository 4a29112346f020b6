"""Tiny seeded CLIP / X-CLIP models built fully in code, for tests and offline runs.

They share the real models' architecture and preprocessing (CLIP image
normalisation, byte-level BPE tokenizer with ``<|startoftext|>`` /
``<|endoftext|>``) at a toy size, with random weights fixed by ``seed``; no file
is downloaded or read. Their scores are meaningless as quality numbers but
exercise exactly the code paths of the real metrics. The command line maps
``--clip tiny`` / ``--xclip tiny`` onto :func:`tiny_clip` / :func:`tiny_xclip`.
"""

from __future__ import annotations

from typing import Any

import torch

TINY_IMAGE_SIZE = 32
"""Input resolution of the tiny vision towers (pixels, square)."""

TINY_TEXT_LENGTH = 32
"""Maximum token count (incl. start/end tokens) of the tiny text towers."""

TINY_NAMES = ("tiny", "tiny-random")
"""Model names that the command line maps onto the tiny builders."""


def byte_level_clip_tokenizer(model_max_length: int = TINY_TEXT_LENGTH) -> Any:
    """A ``CLIPTokenizer`` with the 256 byte-level symbols and no merges.

    The vocabulary is the 256 byte symbols, the same with ``</w>``, then
    ``<|startoftext|>`` (id 512) and ``<|endoftext|>`` (id 513, also padding),
    so the end token has the largest id as in the real CLIP vocabulary.

    Parameters
    ----------
    model_max_length : int
        Longest tokenised text, start and end tokens included.

    Returns
    -------
    transformers.CLIPTokenizer
    """
    from transformers import CLIPTokenizer
    from transformers.convert_slow_tokenizer import bytes_to_unicode

    symbols = list(bytes_to_unicode().values())
    names = symbols + [s + "</w>" for s in symbols] + ["<|startoftext|>", "<|endoftext|>"]
    vocab = {name: i for i, name in enumerate(names)}
    return CLIPTokenizer(vocab=vocab, merges=[], model_max_length=model_max_length)


def _clip_image_processor(image_size: int) -> Any:
    """CLIP-normalising image processor resizing + centre-cropping to ``image_size``."""
    try:  # transformers 5 without torchvision: the PIL backend, without a warning
        from transformers import CLIPImageProcessorPil as ImageProcessor
    except ImportError:
        from transformers import CLIPImageProcessor as ImageProcessor
    return ImageProcessor(
        size={"shortest_edge": image_size},
        crop_size={"height": image_size, "width": image_size},
    )


def _video_image_processor(image_size: int) -> Any:
    """VideoMAE-style frame processor (what X-CLIP checkpoints ship) at ``image_size``."""
    try:
        from transformers import VideoMAEImageProcessorPil as ImageProcessor
    except ImportError:
        from transformers import VideoMAEImageProcessor as ImageProcessor
    from transformers.image_utils import OPENAI_CLIP_MEAN, OPENAI_CLIP_STD

    return ImageProcessor(
        size={"shortest_edge": image_size},
        crop_size={"height": image_size, "width": image_size},
        image_mean=OPENAI_CLIP_MEAN,
        image_std=OPENAI_CLIP_STD,
    )


def _text_ids(tokenizer: Any) -> dict[str, int]:
    """Vocabulary size and special-token ids for a text-tower config."""
    return {
        "vocab_size": len(tokenizer),
        "bos_token_id": int(tokenizer.bos_token_id),
        "eos_token_id": int(tokenizer.eos_token_id),
        "pad_token_id": int(tokenizer.pad_token_id),
    }


#: Width, depth and heads shared by every tiny tower (text, vision, video).
_TOWER = {"hidden_size": 32, "intermediate_size": 64, "num_hidden_layers": 2, "num_attention_heads": 4}


def _text_tower(tokenizer: Any) -> dict[str, Any]:
    """Config dict of a tiny text tower for ``tokenizer``."""
    return {**_TOWER, **_text_ids(tokenizer), "max_position_embeddings": TINY_TEXT_LENGTH}


def _seeded(model_cls: Any, config: Any, seed: int) -> Any:
    """``model_cls(config)`` in eval mode, its weights drawn from ``seed`` (global RNG untouched)."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        model = model_cls(config)
    return model.eval()


def tiny_clip(seed: int = 0) -> tuple[Any, Any]:
    """A tiny random ``CLIPModel`` and its ``CLIPProcessor``, seeded.

    Towers: width 32, 2 layers, 4 heads; images 32×32 px in 8-px patches;
    projection dimension 16. The global torch RNG state is left untouched.

    Parameters
    ----------
    seed : int
        Weights are a deterministic function of the seed.

    Returns
    -------
    tuple
        ``(model, processor)``, the model in ``eval`` mode on the CPU, float32;
        ``ClipIdentity(*tiny_clip())`` is ready to use.
    """
    from transformers import CLIPConfig, CLIPModel, CLIPProcessor

    tokenizer = byte_level_clip_tokenizer()
    config = CLIPConfig(
        text_config=_text_tower(tokenizer),
        vision_config={**_TOWER, "image_size": TINY_IMAGE_SIZE, "patch_size": 8},
        projection_dim=16,
    )
    processor = CLIPProcessor(image_processor=_clip_image_processor(TINY_IMAGE_SIZE), tokenizer=tokenizer)
    return _seeded(CLIPModel, config, seed), processor


def tiny_xclip(seed: int = 0, num_frames: int = 8) -> tuple[Any, Any]:
    """A tiny random ``XCLIPModel`` and its ``XCLIPProcessor``, seeded.

    Towers: width 32, 2 layers, 4 heads; frames 32×32 px in 8-px patches;
    projection, multi-frame-integration and prompt width 16; ``num_frames``
    frames per clip like X-CLIP base (8). The global torch RNG state is left
    untouched.

    Parameters
    ----------
    seed : int
        Weights are a deterministic function of the seed.
    num_frames : int
        Frames the video tower takes per clip.

    Returns
    -------
    tuple
        ``(model, processor)``, the model in ``eval`` mode on the CPU, float32;
        ``XClipAlignment(*tiny_xclip())`` is ready to use.
    """
    from transformers import XCLIPConfig, XCLIPModel, XCLIPProcessor

    tokenizer = byte_level_clip_tokenizer()
    projection = 16
    config = XCLIPConfig(
        text_config=_text_tower(tokenizer),
        vision_config={**_TOWER, "image_size": TINY_IMAGE_SIZE, "patch_size": 8,
                       "num_frames": num_frames, "mit_hidden_size": projection,
                       "mit_intermediate_size": 32, "mit_num_hidden_layers": 1,
                       "mit_num_attention_heads": 2},
        projection_dim=projection,
        prompt_layers=1,
        prompt_num_attention_heads=2,
    )
    processor = XCLIPProcessor(image_processor=_video_image_processor(TINY_IMAGE_SIZE), tokenizer=tokenizer)
    return _seeded(XCLIPModel, config, seed), processor
