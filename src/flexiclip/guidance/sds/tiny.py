"""A tiny, seeded, random-weight text-to-video stack built entirely in code.

It has the same layout as ModelScope ``text-to-video-ms-1.7b`` (``UNet3DConditionModel``,
``AutoencoderKL`` with an 8× spatial downsampling, ``CLIPTextModel`` + ``CLIPTokenizer``,
DDPM noise schedule) but about 1.5 M parameters, so tests and offline runs need no
downloaded weights. Its predictions are meaningless; its shapes, dtypes and code paths
are the real ones.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from diffusers import AutoencoderKL, DDPMScheduler, UNet3DConditionModel
from transformers import CLIPTextConfig, CLIPTextModel, CLIPTokenizer

from flexiclip.guidance.sds.components import text_to_video_components

#: Maximum prompt length (tokens) of the tiny tokenizer / text encoder.
TINY_MAX_LENGTH = 77
BOS_TOKEN = "<|startoftext|>"
EOS_TOKEN = "<|endoftext|>"


def _bytes_to_unicode() -> dict[int, str]:
    """GPT-2 / CLIP byte-level alphabet: each of the 256 bytes → one printable symbol."""
    printable = (
        list(range(ord("!"), ord("~") + 1))
        + list(range(ord("¡"), ord("¬") + 1))
        + list(range(ord("®"), ord("ÿ") + 1))
    )
    codes = printable[:]
    extra = 0
    for byte in range(256):
        if byte not in printable:
            printable.append(byte)
            codes.append(256 + extra)
            extra += 1
    return dict(zip(printable, [chr(c) for c in codes]))


def tiny_clip_tokenizer() -> CLIPTokenizer:
    """A CLIP BPE tokenizer with no merges: every byte is one token.

    Vocabulary: the 256 byte-level symbols, the same 256 with the ``</w>`` end-of-word
    suffix, then ``<|startoftext|>`` and ``<|endoftext|>`` (514 tokens).
    """
    symbols = list(_bytes_to_unicode().values())
    vocab: dict[str, int] = {}
    for symbol in symbols:
        vocab[symbol] = len(vocab)
    for symbol in symbols:
        vocab[symbol + "</w>"] = len(vocab)
    vocab[BOS_TOKEN] = len(vocab)
    vocab[EOS_TOKEN] = len(vocab)
    return CLIPTokenizer(
        vocab=vocab,
        merges=[],
        bos_token=BOS_TOKEN,
        eos_token=EOS_TOKEN,
        pad_token=EOS_TOKEN,
        unk_token=EOS_TOKEN,
        model_max_length=TINY_MAX_LENGTH,
    )


def tiny_text_to_video_components(seed: int = 0) -> dict[str, Any]:
    """Build the tiny stack, deterministically from ``seed``.

    Parameters
    ----------
    seed:
        Seed of the weight initialisation (a local ``torch`` RNG fork, the global RNG
        state is left untouched).

    Returns
    -------
    dict
        ``unet`` (:class:`UNet3DConditionModel`, latents ``(B, 4, F, h, w)``),
        ``vae`` (:class:`AutoencoderKL`, 8× downsampling: ``64²`` frames → ``8²``),
        ``text_encoder`` (:class:`CLIPTextModel`, hidden size 32), ``tokenizer``
        (:class:`CLIPTokenizer`) and ``scheduler`` (:class:`DDPMScheduler`, the
        ModelScope β schedule). Models are float32, on the CPU, in eval mode and frozen.
    """
    tokenizer = tiny_clip_tokenizer()
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        unet = UNet3DConditionModel(
            sample_size=8,
            in_channels=4,
            out_channels=4,
            down_block_types=("CrossAttnDownBlock3D", "DownBlock3D"),
            up_block_types=("UpBlock3D", "CrossAttnUpBlock3D"),
            block_out_channels=(32, 64),
            layers_per_block=1,
            cross_attention_dim=32,
            attention_head_dim=4,
            norm_num_groups=8,
        )
        vae = AutoencoderKL(
            in_channels=3,
            out_channels=3,
            down_block_types=("DownEncoderBlock2D",) * 4,
            up_block_types=("UpDecoderBlock2D",) * 4,
            block_out_channels=(8, 16, 32, 32),
            layers_per_block=1,
            latent_channels=4,
            norm_num_groups=8,
            sample_size=64,
        )
        text_config = CLIPTextConfig(
            vocab_size=len(tokenizer),
            hidden_size=32,
            intermediate_size=64,
            projection_dim=32,
            num_hidden_layers=2,
            num_attention_heads=4,
            max_position_embeddings=TINY_MAX_LENGTH,
            bos_token_id=tokenizer.bos_token_id,
            eos_token_id=tokenizer.eos_token_id,
            pad_token_id=tokenizer.pad_token_id,
        )
        text_encoder = CLIPTextModel(text_config)
    scheduler = DDPMScheduler(
        num_train_timesteps=1000,
        beta_start=0.00085,
        beta_end=0.012,
        beta_schedule="scaled_linear",
        clip_sample=False,
        prediction_type="epsilon",
    )
    return text_to_video_components(unet, vae, text_encoder, tokenizer, scheduler)


def save_text_to_video_components(components: dict[str, Any], folder: Path) -> Path:
    """Save a text-to-video stack as a diffusers pipeline folder.

    Writes ``model_index.json`` and the ``unet/ vae/ text_encoder/ tokenizer/
    scheduler/`` subfolders (safetensors), loadable with
    :func:`flexiclip.guidance.sds.loading.load_text_to_video_components`.

    Parameters
    ----------
    components:
        Dict with keys ``unet, vae, text_encoder, tokenizer, scheduler``.
    folder:
        Destination folder (created if needed).

    Returns
    -------
    Path
        ``folder``.
    """
    # Imported here: the pipeline class is deprecated in diffusers and logs a warning
    # when instantiated; only saving needs it.
    from diffusers import TextToVideoSDPipeline

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    pipeline = TextToVideoSDPipeline(
        vae=components["vae"],
        text_encoder=components["text_encoder"],
        tokenizer=components["tokenizer"],
        unet=components["unet"],
        scheduler=components["scheduler"],
    )
    pipeline.save_pretrained(str(folder), safe_serialization=True)
    return folder
