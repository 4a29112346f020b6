"""Real-size safety of video SDS: VAE dtype, fp16 variant fallback, prediction type, memory decisions."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import torch

from flexiclip.errors import ModelNotFoundError
from flexiclip.guidance.sds import loading
from flexiclip.guidance.sds.components import vae_dtype_for
from flexiclip.guidance.sds.loading import load_text_to_video_components
from flexiclip.guidance.sds.tiny import save_text_to_video_components, tiny_text_to_video_components
from flexiclip.guidance.sds.vae_memory import use_vae_checkpoint, vae_activation_bytes
from flexiclip.guidance.sds.video_sds import SDSConfig, VideoSDSGuidance

FRAMES, SIZE = 4, 64


def _video(seed: int = 1) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.rand(FRAMES, 3, SIZE, SIZE, generator=g).requires_grad_(True)


def _pixel_gradient(parts: dict[str, Any], config: SDSConfig) -> torch.Tensor:
    guide = VideoSDSGuidance(**parts, prompt="a man dancing", config=config)
    video = _video()
    draw = guide.draw_noise(video, torch.Generator().manual_seed(0))
    guide(video, draw=draw).losses["sds"].backward()
    return video.grad


def test_vae_dtype_rule_keeps_the_latent_gradient_representable() -> None:
    assert vae_dtype_for(torch.float16) == torch.float32
    assert vae_dtype_for(torch.bfloat16) == torch.bfloat16
    assert vae_dtype_for(torch.float32) == torch.float32
    # mean reduction over a 24×4×32×32 latent: ∂L/∂z = g / 98304 ≈ 1e-5·g; g ~ 0.1 → ~1e-6
    grad = torch.full((1000,), 0.1 / (24 * 4 * 32 * 32))
    for dtype in (torch.float16, vae_dtype_for(torch.float16), torch.bfloat16):
        kept = grad.to(dtype).float()
        rel = ((kept - grad).abs() / grad).max().item()
        if dtype == torch.float16:
            assert kept.max() < torch.finfo(torch.float16).tiny and rel > 1e-3  # subnormal: precision lost
        else:
            assert rel < 1e-2  # keeps its size


def test_fp16_vae_is_promoted_and_bf16_gives_the_same_gradient_as_fp32() -> None:
    parts = tiny_text_to_video_components(seed=0)
    reference = _pixel_gradient(parts, SDSConfig(vae_chunk=4))
    half = tiny_text_to_video_components(seed=0)
    half["vae"].to(torch.float16)
    guide = VideoSDSGuidance(**half, prompt="x", config=SDSConfig())
    assert guide.vae.dtype == torch.float32  # never an fp16 VAE
    bf16 = tiny_text_to_video_components(seed=0)
    grad = _pixel_gradient(bf16, SDSConfig(weights_dtype="bfloat16", vae_chunk=4))
    assert bf16["unet"].dtype == torch.bfloat16 and bf16["vae"].dtype == torch.float32
    assert (grad != 0).float().mean() == (reference != 0).float().mean()
    cosine = torch.nn.functional.cosine_similarity(grad.flatten(), reference.flatten(), dim=0)
    assert cosine > 0.95 and 0.7 < grad.norm() / reference.norm() < 1.3


def test_fp16_asks_for_the_variant_and_falls_back_to_plain_files(tmp_path: Path,
                                                                monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    folder = save_text_to_video_components(tiny_text_to_video_components(seed=0), tmp_path / "tiny")
    asked: list[str | None] = []
    original = loading._with_variant

    def spy(load, source, subfolder, variant, **kw):
        asked.append(variant)
        return original(load, source, subfolder, variant, **kw)

    monkeypatch.setattr(loading, "_with_variant", spy)
    parts = load_text_to_video_components(str(folder), dtype=torch.float16)  # the folder has no fp16 files
    assert asked == ["fp16"] * 3
    assert parts["unet"].dtype == torch.float16 and parts["text_encoder"].dtype == torch.float16
    assert parts["vae"].dtype == torch.float32
    asked.clear()
    load_text_to_video_components(str(folder), dtype=torch.float32)
    assert asked == [None] * 3


def test_prediction_types(monkeypatch: pytest.MonkeyPatch) -> None:
    parts = tiny_text_to_video_components(seed=0)
    parts["scheduler"].register_to_config(prediction_type="sample")
    with pytest.raises(ModelNotFoundError) as info:
        VideoSDSGuidance(**parts, prompt="x")
    assert "\n" not in str(info.value) and "'sample'" in str(info.value)
    parts["scheduler"].register_to_config(prediction_type="v_prediction")
    guide = VideoSDSGuidance(**parts, prompt="x")
    # a UNet that predicts v exactly: ε is recovered from (v, z_t)
    g = torch.Generator().manual_seed(0)
    z0, eps = torch.randn(1, 4, 2, 8, 8, generator=g), torch.randn(1, 4, 2, 8, 8, generator=g)
    t = torch.tensor(700)
    abar = guide.alphas_cumprod[700]
    noisy = abar.sqrt() * z0 + (1 - abar).sqrt() * eps
    v = abar.sqrt() * eps - (1 - abar).sqrt() * z0
    torch.testing.assert_close(guide.epsilon_from_v(v, noisy, t), eps, rtol=1e-5, atol=1e-5)

    class VUnet(torch.nn.Module):
        dtype = torch.float32

        def forward(self, sample, timestep, encoder_hidden_states):
            return type("Out", (), {"sample": v.expand_as(sample)})()

    monkeypatch.setattr(guide, "unet", VUnet())
    torch.testing.assert_close(guide.predict_noise(noisy, t, guide.text_embeddings[:1]), eps, rtol=1e-5, atol=1e-5)
    parts["scheduler"].register_to_config(prediction_type="epsilon")
    assert VideoSDSGuidance(**parts, prompt="x").predict_noise(noisy, t, guide.text_embeddings[:1]).shape == v.shape


def test_vae_checkpoint_decision() -> None:
    cpu, cuda = torch.device("cpu"), torch.device("cuda")
    assert use_vae_checkpoint(cpu, 1, 10**12)  # always on the CPU
    assert not use_vae_checkpoint(cuda, 4 * 2**30, 20 * 2**30)
    assert use_vae_checkpoint(cuda, 12 * 2**30, 20 * 2**30)
    vae = tiny_text_to_video_components(seed=0)["vae"]
    one = vae_activation_bytes(vae, 1, 256, 256, torch.float32)
    assert vae_activation_bytes(vae, 24, 256, 256, torch.float32) == 24 * one
    assert vae_activation_bytes(vae, 24, 256, 256, torch.float16) * 2 == 24 * one

    class SD:  # the SD VAE: 24 frames at 256² in fp32 are ~tens of GB, far over a 24 GB card's half
        config = type("C", (), {"block_out_channels": (128, 256, 512, 512), "layers_per_block": 2})()

    need = vae_activation_bytes(SD(), 24, 256, 256, torch.float32)
    assert 8 * 2**30 < need < 64 * 2**30
    assert use_vae_checkpoint(cuda, need, 22 * 2**30)


def test_default_checkpointing_on_cpu_gives_the_same_gradient() -> None:
    parts = tiny_text_to_video_components(seed=0)
    auto = _pixel_gradient(parts, SDSConfig())
    plain = _pixel_gradient(parts, SDSConfig(vae_checkpoint=False, vae_chunk=FRAMES))
    torch.testing.assert_close(auto, plain, rtol=1e-4, atol=1e-8)
