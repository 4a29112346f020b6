"""Video score distillation (SDS) with a diffusers text-to-video model.

Maths (docs/maths.md §6, paper §3.4), for a rendered video ``X`` (``N×3×H×W`` in ``[0, 1]``):

* ``z = E(2X − 1) · scaling_factor``: VAE posterior means, encoded WITH gradient,
  ``vae_chunk`` frames at a time (:mod:`~flexiclip.guidance.sds.vae_memory`), arranged
  as UNet3D latents ``(1, C, N, h, w)``.
* ``t' ~ U{t_min·T, …, t_max·T}`` (integer training timesteps), ``ε ~ N(0, I)``,
  ``z_t' = √ᾱ_t' z + √(1 − ᾱ_t') ε`` (``scheduler.add_noise``).
* Classifier-free guidance in the convention of the paper and docs/maths.md:
  ``ε̂ = (1 + s) ε̂(z_t'; y) − s ε̂(z_t'; ∅) = ε̂_c + s (ε̂_c − ε̂_u)``. diffusers'
  pipelines write ``ε̂_u + g (ε̂_c − ε̂_u)``; the two agree for ``g = 1 + s``, so the
  default ``s = 50`` (the paper's) is diffusers' ``guidance_scale = 51``, and ``s = 0``
  is the plain conditional prediction.
* ``w(t') = 1 − ᾱ_t'``; the SDS gradient on ``z`` is ``g = w (ε̂ − ε)`` (UNet Jacobian
  omitted). It reaches ``X`` through the VAE by the reparameterisation
  ``L_SDS = 0.5‖z − sg(z − g)‖² / norm`` (:func:`~flexiclip.guidance.base.surrogate_loss`),
  so ``∂L_SDS/∂z = g / norm`` exactly; ``norm = z.numel()`` for ``reduction="mean"``
  (default, keeps the loss scale independent of the video size and comparable with the
  mean Jacobian term of the flow loss) or ``1`` for ``"sum"`` (DreamFusion's ``∂L/∂z = g``).
* Flow score term (reference ``X_{J^P}`` given): the same ``(t', ε)`` noises both
  latents; with the UNet Jacobian omitted as in SDS the gradient on ``z_J`` is
  ``w (ε̂_c(z_J,t') − sg(ε̂_c(z_{J^P},t')))``, applied the same way. Its logged value is
  ``mean (ε̂_J − ε̂_{J^P})²``. The score ``∇ log p_t'`` itself is ``−ε̂_c / √(1 − ᾱ_t')``.

One UNet3D call per step, under ``torch.no_grad``, with the rows
``[X_J cond, X_J uncond, X_{J^P} cond]`` (the last only with a reference).
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor

from flexiclip.errors import ModelNotFoundError
from flexiclip.guidance.base import GuidanceOutput, NoiseDraw, Reduction, check_reference, rng_device, surrogate_loss
from flexiclip.guidance.sds.components import freeze, resolve_dtype, vae_dtype_for
from flexiclip.guidance.sds.vae_memory import encode_frames

logger = logging.getLogger(__name__)


@dataclass
class SDSConfig:
    """Configuration of :class:`VideoSDSGuidance`.

    Attributes
    ----------
    guidance_scale:
        ``s`` in ``ε̂ = (1+s) ε̂_c − s ε̂_u`` (paper: 50; diffusers' scale is ``1 + s``).
    t_min, t_max:
        Range of ``t'`` as fractions of the scheduler's training timesteps.
    vae_chunk:
        Frames encoded per VAE call (bounds the peak memory of the encode);
        ``None`` (default): 2 on the CPU, 4 on a GPU.
    latent_size:
        If set, frames are resized to ``latent_size × vae_scale_factor`` before the VAE
        (e.g. 32 for ModelScope's 256² training size); ``None`` keeps the render size,
        which must then be divisible by the VAE's downsampling factor.
    reduction:
        ``"mean"`` (loss normalised by the latent size) or ``"sum"`` (``∂L/∂z = g``).
    grad_clip:
        If set, the SDS gradient ``g`` is clamped elementwise to ``[−c, c]``.
    weights_dtype:
        If set (``"float16"``, ``"bfloat16"``), the UNet and text encoder are cast to
        it at construction (use on CUDA); ``None`` keeps them as given. The VAE
        follows :func:`vae_dtype_for` (never float16: see there).
    sdpa:
        Use PyTorch scaled-dot-product attention processors in the UNet and VAE.
    vae_slicing:
        Call ``vae.enable_slicing()`` (one frame per VAE batch inside a chunk).
    vae_checkpoint:
        Recompute each VAE chunk in the backward pass (activation checkpointing):
        memory of one chunk instead of all frames, one more VAE forward per step.
        ``None`` (default) decides per call with
        :func:`~flexiclip.guidance.sds.vae_memory.use_vae_checkpoint`: always
        on the CPU, on a GPU when the estimated activations of all frames exceed
        half of the free memory.
    cpu_offload:
        Keep the UNet on the CPU and move it to the video's device only for its
        forward (for small GPUs); the VAE stays where it is (it is needed in backward).
    """

    guidance_scale: float = 50.0
    t_min: float = 0.02
    t_max: float = 0.98
    vae_chunk: int | None = None
    latent_size: int | None = None
    reduction: Reduction = "mean"
    grad_clip: float | None = None
    weights_dtype: str | None = None
    sdpa: bool = True
    vae_slicing: bool = False
    vae_checkpoint: bool | None = None
    cpu_offload: bool = False


#: Prediction types of the UNet the guidance understands (scheduler ``prediction_type``).
PREDICTION_TYPES = ("epsilon", "v_prediction")


def classifier_free_guidance(eps_cond: Tensor, eps_uncond: Tensor, scale: float) -> Tensor:
    """``ε̂ = ε̂_c + s (ε̂_c − ε̂_u)``, i.e. ``(1 + s) ε̂_c − s ε̂_u`` (any equal shapes)."""
    return eps_cond + scale * (eps_cond - eps_uncond)


@contextmanager
def _placed(module: torch.nn.Module, device: torch.device, enabled: bool) -> Iterator[None]:
    """Move ``module`` to ``device`` for the block and back afterwards (if ``enabled``)."""
    if not enabled:
        yield
        return
    home = next(module.parameters()).device
    module.to(device)
    try:
        yield
    finally:
        module.to(home)


class VideoSDSGuidance:
    """Text-to-video SDS guidance implementing the :class:`~flexiclip.guidance.base.Guidance` protocol.

    Parameters
    ----------
    unet:
        ``UNet3DConditionModel``-like: ``unet(sample (B,C,F,h,w), timestep,
        encoder_hidden_states=(B,L,D)).sample``.
    vae:
        ``AutoencoderKL``-like with ``encode(x).latent_dist.mean`` and
        ``config.scaling_factor``.
    text_encoder, tokenizer:
        CLIP text encoder and tokenizer (used once, at construction).
    scheduler:
        A diffusers noise scheduler with ``alphas_cumprod``, ``add_noise`` and
        ``config.num_train_timesteps``.
    prompt:
        The text prompt ``y``.
    config:
        :class:`SDSConfig` (defaults if ``None``).
    negative_prompt:
        Text for the unconditional branch (``""`` is the paper's ``∅``).

    The models are frozen (``requires_grad_(False)``, eval mode) and not copied; this
    is a plain class, not an ``nn.Module``, so the models never enter a checkpoint.
    """

    def __init__(
        self,
        unet: Any,
        vae: Any,
        text_encoder: Any,
        tokenizer: Any,
        scheduler: Any,
        prompt: str,
        config: SDSConfig | None = None,
        negative_prompt: str = "",
    ) -> None:
        self.config = config or SDSConfig()
        if not 0.0 <= self.config.t_min <= self.config.t_max <= 1.0:
            raise ValueError(f"need 0 <= t_min <= t_max <= 1, got {self.config.t_min}, {self.config.t_max}")
        if self.config.vae_chunk is not None and self.config.vae_chunk < 1:
            raise ValueError(f"vae_chunk must be >= 1, got {self.config.vae_chunk}")
        self.unet, self.vae, self.text_encoder = unet, vae, text_encoder
        self.tokenizer, self.scheduler = tokenizer, scheduler
        self.prompt, self.negative_prompt = prompt, negative_prompt
        freeze((unet, vae, text_encoder))
        if self.config.weights_dtype is not None:
            wanted = resolve_dtype(self.config.weights_dtype)
            for model in (unet, text_encoder):
                if model.dtype != wanted:
                    model.to(dtype=wanted)
        if vae.dtype != vae_dtype_for(vae.dtype):  # an fp16 VAE would flush the SDS gradient
            vae.to(dtype=vae_dtype_for(vae.dtype))
        self.prediction_type = str(getattr(scheduler.config, "prediction_type", "epsilon") or "epsilon")
        if self.prediction_type not in PREDICTION_TYPES:
            raise ModelNotFoundError(
                f"the model's scheduler predicts {self.prediction_type!r}; video SDS supports "
                f"{' and '.join(PREDICTION_TYPES)} models")
        if self.config.sdpa:
            from diffusers.models.attention_processor import AttnProcessor2_0

            for model in (unet, vae):
                if hasattr(model, "set_attn_processor"):
                    model.set_attn_processor(AttnProcessor2_0())
        if self.config.vae_slicing and hasattr(vae, "enable_slicing"):
            vae.enable_slicing()
        self.num_train_timesteps = int(scheduler.config.num_train_timesteps)
        self.alphas_cumprod: Tensor = scheduler.alphas_cumprod.detach().to("cpu", torch.float32)
        self.vae_scale_factor = 2 ** (len(vae.config.block_out_channels) - 1)
        self.latent_channels = int(unet.config.in_channels)
        #: ``(2, L, D)`` text embeddings ``[prompt, negative prompt]``, computed once.
        self.text_embeddings = self._encode_text([prompt, negative_prompt])
        logger.debug(
            "video SDS: prompt %r, s=%s, t' in [%s, %s] of %d, VAE factor %d",
            prompt, self.config.guidance_scale, self.config.t_min, self.config.t_max,
            self.num_train_timesteps, self.vae_scale_factor,
        )

    # ------------------------------------------------------------------ text / VAE
    @torch.no_grad()
    def _encode_text(self, prompts: list[str]) -> Tensor:
        """CLIP hidden states ``(len(prompts), L, D)`` of padded prompts, detached."""
        tokens = self.tokenizer(
            prompts,
            padding="max_length",
            max_length=self.tokenizer.model_max_length,
            truncation=True,
            return_tensors="pt",
        )
        device = next(self.text_encoder.parameters()).device
        mask = None
        if getattr(self.text_encoder.config, "use_attention_mask", False):
            mask = tokens.attention_mask.to(device)
        return self.text_encoder(tokens.input_ids.to(device), attention_mask=mask)[0].detach()

    def _frames(self, video: Tensor) -> Tensor:
        """``(N,3,H,W)`` in ``[0,1]`` → VAE input ``(N,3,H',W')`` in ``[−1,1]``."""
        if video.ndim != 4 or video.shape[1] != 3:
            raise ValueError(f"video must be (N, 3, H, W), got {tuple(video.shape)}")
        factor = self.vae_scale_factor
        if self.config.latent_size is not None:
            size = self.config.latent_size * factor
            if tuple(video.shape[-2:]) != (size, size):
                down = video.shape[-1] > size
                video = F.interpolate(video, size=(size, size), mode="bilinear", align_corners=False, antialias=down)
        elif video.shape[-1] % factor or video.shape[-2] % factor:
            raise ValueError(
                f"frame size {tuple(video.shape[-2:])} is not divisible by the VAE factor {factor}; "
                "set SDSConfig.latent_size"
            )
        return video * 2.0 - 1.0

    def encode(self, video: Tensor) -> Tensor:
        """Latents ``(1, C, N, h, w)`` (float32, × scaling factor), differentiable w.r.t. ``video``."""
        latents = encode_frames(self.vae, self._frames(video), self.config.vae_chunk, self.config.vae_checkpoint)
        return latents.permute(1, 0, 2, 3).unsqueeze(0)

    def latent_shape(self, video: Tensor) -> tuple[int, int, int, int, int]:
        """``(1, C, N, h, w)``: the latent shape of ``video`` ``(N,3,H,W)``."""
        size = video.shape[-2:]
        if self.config.latent_size is not None:
            h = w = self.config.latent_size
        else:
            h, w = size[0] // self.vae_scale_factor, size[1] // self.vae_scale_factor
        return (1, self.latent_channels, int(video.shape[0]), int(h), int(w))

    # ------------------------------------------------------------------ diffusion
    def draw_noise(self, video: Tensor, generator: torch.Generator | None = None) -> NoiseDraw:
        """Draw ``t'`` (integer timestep) and ``ε`` (latent-shaped) on ``video``'s device.

        Random numbers come from ``generator`` (on its own device; the global RNG when
        ``None``): first ``t'``, then ``ε``, so a seed fixes the draw.
        """
        t_count = self.num_train_timesteps
        low = min(max(int(round(self.config.t_min * t_count)), 0), t_count - 1)
        high = min(max(int(round(self.config.t_max * t_count)), low), t_count - 1)
        device = rng_device(generator)
        timestep = torch.randint(low, high + 1, (), generator=generator, device=device)
        noise = torch.randn(self.latent_shape(video), generator=generator, device=device)
        weight = 1.0 - self.alphas_cumprod[int(timestep)]
        return NoiseDraw(timestep=timestep, noise=noise, weight=weight).to(video.device)

    def add_noise(self, latents: Tensor, draw: NoiseDraw) -> Tensor:
        """``z_t' = √ᾱ z + √(1−ᾱ) ε`` for latents ``(B, C, N, h, w)``."""
        return self.scheduler.add_noise(latents, draw.noise.to(latents), draw.timestep.reshape(1))

    @torch.no_grad()
    def predict_noise(self, noisy: Tensor, timestep: Tensor, embeddings: Tensor) -> Tensor:
        """One batched UNet call: ``ε̂`` ``(B, C, N, h, w)`` float32 for rows of ``noisy``."""
        dtype = self.unet.dtype
        with _placed(self.unet, noisy.device, self.config.cpu_offload):
            out = self.unet(
                noisy.to(dtype),
                timestep.to(noisy.device).reshape(()),
                encoder_hidden_states=embeddings.to(noisy.device, dtype),
            ).sample
        out = out.float()
        if self.prediction_type == "v_prediction":
            out = self.epsilon_from_v(out, noisy.float(), timestep)
        return out

    def epsilon_from_v(self, v: Tensor, noisy: Tensor, timestep: Tensor) -> Tensor:
        """``ε = √(1−ᾱ) z_t + √ᾱ v`` for a v-prediction ``v = √ᾱ ε − √(1−ᾱ) z₀``."""
        abar = self.alphas_cumprod[int(timestep)].to(noisy.device)
        return (1.0 - abar).sqrt() * noisy + abar.sqrt() * v

    def sigma(self, draw: NoiseDraw) -> Tensor:
        """``√(1 − ᾱ_t')`` (``()`` tensor on the draw's device)."""
        return (1.0 - self.alphas_cumprod[int(draw.timestep)]).sqrt().to(draw.noise.device)

    @torch.no_grad()
    def score(self, video: Tensor, draw: NoiseDraw) -> Tensor:
        """Conditional score ``−ε̂_c(z_t', t') / √(1−ᾱ_t')`` ``(1, C, N, h, w)``, detached."""
        noisy = self.add_noise(self.encode(video), draw)
        eps = self.predict_noise(noisy, draw.timestep, self.text_embeddings[:1])
        return -eps / self.sigma(draw)

    def __call__(self, video: Tensor, reference: Tensor | None = None, draw: NoiseDraw | None = None,
                 generator: torch.Generator | None = None) -> GuidanceOutput:
        """SDS (and flow-score) losses of ``video`` ``(N,3,H,W)`` in ``[0,1]``.

        Parameters
        ----------
        video:
            Rendered frames ``X_J``, carrying autograd history.
        reference:
            ``X_{J^P}`` ``(N,3,H,W)`` (treated as a constant), or ``None``.
        draw:
            The ``(t', ε)`` to use; drawn from ``generator`` when ``None``.
        generator:
            RNG for the draw.

        Returns
        -------
        GuidanceOutput
            ``losses["sds"]`` and, with a reference, ``losses["flow_score"]`` (``()``
            tensors); ``logs`` t, w, sds, sds_grad_rms, flow_score; ``tensors``
            latents, eps_cond, eps_uncond, eps_guided, grad_sds (and eps_ref, grad_flow).
        """
        check_reference(video, reference)
        if draw is None:
            draw = self.draw_noise(video, generator)
        draw = draw.to(video.device)
        latents = self.encode(video)
        if tuple(draw.noise.shape) != tuple(latents.shape):
            raise ValueError(f"noise {tuple(draw.noise.shape)} does not match latents {tuple(latents.shape)}")
        cond, uncond = self.text_embeddings[:1], self.text_embeddings[1:2]
        with torch.no_grad():
            noisy = self.add_noise(latents.detach(), draw)
            rows, embeddings = [noisy, noisy], [cond, uncond]
            if reference is not None:
                rows.append(self.add_noise(self.encode(reference.detach()), draw))
                embeddings.append(cond)
            eps = self.predict_noise(torch.cat(rows), draw.timestep, torch.cat(embeddings))
        eps_cond, eps_uncond = eps[0:1], eps[1:2]
        eps_guided = classifier_free_guidance(eps_cond, eps_uncond, self.config.guidance_scale)
        weight = draw.weight.to(eps)
        grad = weight * (eps_guided - draw.noise.to(eps))
        if self.config.grad_clip is not None:
            grad = grad.clamp(-self.config.grad_clip, self.config.grad_clip)
        losses = {"sds": surrogate_loss(latents, grad, self.config.reduction)}
        logs = {
            "t": float(draw.timestep),
            "w": float(draw.weight),
            "sds": float(losses["sds"].detach()),
            "sds_grad_rms": float(grad.square().mean().sqrt()),
        }
        tensors = {
            "latents": latents.detach(),
            "eps_cond": eps_cond,
            "eps_uncond": eps_uncond,
            "eps_guided": eps_guided,
            "grad_sds": grad,
        }
        if reference is not None:
            eps_ref = eps[2:3]
            difference = eps_cond - eps_ref
            grad_flow = weight * difference
            losses["flow_score"] = surrogate_loss(latents, grad_flow, self.config.reduction)
            logs["flow_score"] = float(difference.square().mean())
            tensors["eps_ref"] = eps_ref
            tensors["grad_flow"] = grad_flow
        return GuidanceOutput(losses=losses, logs=logs, tensors=tensors)
