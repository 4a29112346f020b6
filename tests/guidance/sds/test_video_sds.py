"""Video SDS with the tiny random text-to-video stack (offline, seconds on 2 CPU cores)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import torch

from flexiclip.errors import ModelNotFoundError
from flexiclip.guidance.base import Guidance, NoiseDraw
from flexiclip.guidance.sds.loading import load_text_to_video_components
from flexiclip.guidance.sds.tiny import save_text_to_video_components, tiny_text_to_video_components
from flexiclip.guidance.sds.video_sds import SDSConfig, VideoSDSGuidance, classifier_free_guidance

FRAMES, SIZE = 8, 64




@pytest.fixture(scope="module")
def components() -> dict[str, Any]:
    return tiny_text_to_video_components(seed=0)


@pytest.fixture(scope="module")
def guidance(components: dict[str, Any]) -> VideoSDSGuidance:
    return VideoSDSGuidance(**components, prompt="a man dancing", config=SDSConfig())


def _video(seed: int = 1) -> torch.Tensor:
    generator = torch.Generator().manual_seed(seed)
    return torch.rand(FRAMES, 3, SIZE, SIZE, generator=generator).requires_grad_(True)


def _draw(guidance: VideoSDSGuidance, video: torch.Tensor, seed: int = 0) -> NoiseDraw:
    return guidance.draw_noise(video, torch.Generator().manual_seed(seed))


def _states_equal(a: torch.nn.Module, b: torch.nn.Module) -> bool:
    sa, sb = a.state_dict(), b.state_dict()
    return sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)


def test_tiny_stack_is_deterministic_and_leaves_global_rng_alone() -> None:
    state = torch.random.get_rng_state()
    first, second = tiny_text_to_video_components(seed=3), tiny_text_to_video_components(seed=3)
    assert torch.equal(state, torch.random.get_rng_state())
    other = tiny_text_to_video_components(seed=4)
    for key in ("unet", "vae", "text_encoder"):
        assert _states_equal(first[key], second[key])
        assert not _states_equal(first[key], other[key])
        assert not any(p.requires_grad for p in first[key].parameters())
    ids = first["tokenizer"]("a dog").input_ids
    assert ids[0] == first["tokenizer"].bos_token_id and ids[-1] == first["tokenizer"].eos_token_id
    assert len(ids) == len("a dog") + 1  # one token per byte, the space merged as </w>


def test_save_and_load_round_trip_offline(
    components: dict[str, Any], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    folder = save_text_to_video_components(components, tmp_path / "tiny")
    loaded = load_text_to_video_components(str(folder))
    for key in ("unet", "vae", "text_encoder"):
        assert _states_equal(components[key], loaded[key])
    assert loaded["tokenizer"]("a cat waves").input_ids == components["tokenizer"]("a cat waves").input_ids
    assert torch.equal(loaded["scheduler"].alphas_cumprod, components["scheduler"].alphas_cumprod)
    tiny = load_text_to_video_components("tiny-random")
    assert set(tiny) == {"unet", "vae", "text_encoder", "tokenizer", "scheduler"}


@pytest.mark.filterwarnings("ignore:The `local_dir_use_symlinks` argument is deprecated:UserWarning")
def test_missing_models_raise_one_line_model_not_found(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    (tmp_path / "partial" / "unet").mkdir(parents=True)
    for model in ("flexiclip-tests/no-such-model", str(tmp_path / "absent"), str(tmp_path / "partial")):
        with pytest.raises(ModelNotFoundError) as info:
            load_text_to_video_components(model)
        message = str(info.value)
        assert "\n" not in message and model in message
        assert "huggingface-cli download" in message and "--model" in message


def test_one_sds_step_gives_finite_nonzero_video_gradient(guidance: VideoSDSGuidance) -> None:
    assert isinstance(guidance, Guidance)
    video = _video()
    out = guidance(video, generator=torch.Generator().manual_seed(0))
    assert set(out.losses) == {"sds"}
    loss = out.losses["sds"]
    assert loss.ndim == 0 and torch.isfinite(loss)
    loss.backward()
    assert video.grad is not None and torch.isfinite(video.grad).all()
    assert video.grad.abs().max() > 0
    assert 0.02 * 1000 <= out.logs["t"] <= 0.98 * 1000 and 0 < out.logs["w"] < 1


def test_latent_gradient_is_exactly_w_times_eps_hat_minus_eps(guidance: VideoSDSGuidance) -> None:
    video = _video()
    captured: list[torch.Tensor] = []
    original = guidance.encode

    def hooked(frames: torch.Tensor) -> torch.Tensor:
        latents = original(frames)
        if latents.requires_grad:
            latents.retain_grad()
            captured.append(latents)
        return latents

    draw = _draw(guidance, video)
    guidance.encode = hooked  # type: ignore[method-assign]
    try:
        out = guidance(video, draw=draw)
    finally:
        del guidance.encode
    out.losses["sds"].backward()
    latents = captured[0]
    assert latents.shape == (1, 4, FRAMES, SIZE // 8, SIZE // 8)
    grad = out.tensors["grad_sds"]
    assert torch.equal(latents.grad, grad / latents.numel())
    # Recompute w (ε̂ − ε) independently from the UNet and the paper's CFG formula.
    with torch.no_grad():
        noisy = torch.sqrt(guidance.alphas_cumprod[int(draw.timestep)]) * latents.detach()
        noisy = noisy + torch.sqrt(1 - guidance.alphas_cumprod[int(draw.timestep)]) * draw.noise
        eps = guidance.predict_noise(torch.cat([noisy, noisy]), draw.timestep, guidance.text_embeddings)
    s = guidance.config.guidance_scale
    expected = (1 - guidance.alphas_cumprod[int(draw.timestep)]) * ((1 + s) * eps[:1] - s * eps[1:] - draw.noise)
    torch.testing.assert_close(grad, expected, rtol=1e-4, atol=1e-4)
    # ... and it reaches the video through the VAE (vector-Jacobian product).
    (vjp,) = torch.autograd.grad(guidance.encode(video), video, grad / latents.numel())
    torch.testing.assert_close(video.grad, vjp, rtol=1e-5, atol=1e-9)


def test_sum_reduction_gives_the_raw_gradient(components: dict[str, Any]) -> None:
    guide = VideoSDSGuidance(**components, prompt="a man dancing", config=SDSConfig(reduction="sum"))
    video = _video()
    latents = guide.encode(video)
    draw = _draw(guide, video)
    out = guide(video, draw=draw)
    (grad,) = torch.autograd.grad(out.losses["sds"], video)
    (expected,) = torch.autograd.grad(latents, video, out.tensors["grad_sds"])
    torch.testing.assert_close(grad, expected, rtol=1e-5, atol=1e-9)


def test_identical_reference_gives_exactly_zero_flow_score(guidance: VideoSDSGuidance) -> None:
    video = _video()
    draw = _draw(guidance, video, seed=7)
    out = guidance(video, reference=video.detach().clone(), draw=draw)
    assert torch.equal(out.tensors["eps_cond"], out.tensors["eps_ref"])
    assert out.logs["flow_score"] == 0.0
    (grad,) = torch.autograd.grad(out.losses["flow_score"], video)
    assert torch.count_nonzero(grad) == 0
    assert torch.count_nonzero(guidance.score(video, draw) - guidance.score(video.detach().clone(), draw)) == 0


def test_different_reference_gives_nonzero_flow_score(guidance: VideoSDSGuidance) -> None:
    video = _video()
    reference = _video(seed=2).detach()
    draw = _draw(guidance, video, seed=7)
    out = guidance(video, reference=reference, draw=draw)
    assert out.logs["flow_score"] > 0
    difference = out.tensors["eps_cond"] - out.tensors["eps_ref"]
    torch.testing.assert_close(out.tensors["grad_flow"], draw.weight * difference)
    (grad,) = torch.autograd.grad(out.losses["flow_score"], video)
    assert torch.isfinite(grad).all() and grad.abs().max() > 0
    # the reference row is the UNet on the reference latents at the same (t', ε)
    score_ref = guidance.score(reference, draw)
    sigma = guidance.sigma(draw)
    torch.testing.assert_close(-out.tensors["eps_ref"] / sigma, score_ref, rtol=1e-4, atol=1e-4)


def test_same_seed_same_draw(guidance: VideoSDSGuidance) -> None:
    video = _video()
    a, b, c = _draw(guidance, video, 11), _draw(guidance, video, 11), _draw(guidance, video, 12)
    assert torch.equal(a.timestep, b.timestep) and torch.equal(a.noise, b.noise) and torch.equal(a.weight, b.weight)
    assert not torch.equal(a.noise, c.noise)
    assert a.noise.shape == guidance.latent_shape(video)
    assert torch.equal(a.weight, 1 - guidance.alphas_cumprod[int(a.timestep)])
    steps = torch.stack([_draw(guidance, video, s).timestep for s in range(40)])
    assert steps.min() >= 20 and steps.max() <= 980 and steps.unique().numel() > 30


def test_guidance_scale_zero_is_the_conditional_prediction(components: dict[str, Any]) -> None:
    cond, uncond = torch.randn(2, 1, 4, 2, 3, 3).unbind(0)
    assert torch.equal(classifier_free_guidance(cond, uncond, 0.0), cond)
    # paper (1+s)c − s u == diffusers u + g (c − u) with g = 1 + s
    torch.testing.assert_close(classifier_free_guidance(cond, uncond, 50.0), uncond + 51.0 * (cond - uncond))
    guide = VideoSDSGuidance(**components, prompt="a man dancing", config=SDSConfig(guidance_scale=0.0))
    video = _video()
    out = guide(video, draw=_draw(guide, video))
    assert torch.equal(out.tensors["eps_guided"], out.tensors["eps_cond"])
    assert not torch.equal(out.tensors["eps_cond"], out.tensors["eps_uncond"])


def test_chunking_and_checkpointing_do_not_change_the_gradient(components: dict[str, Any]) -> None:
    grads = []
    for chunk, ckpt in ((8, False), (3, True)):
        guide = VideoSDSGuidance(
            **components, prompt="a man dancing", config=SDSConfig(vae_chunk=chunk, vae_checkpoint=ckpt)
        )
        video = _video()
        out = guide(video, draw=_draw(guide, video))
        out.losses["sds"].backward()
        grads.append(video.grad)
    torch.testing.assert_close(grads[0], grads[1], rtol=1e-4, atol=1e-8)
