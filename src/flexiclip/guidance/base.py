"""The ``Guidance`` protocol shared by every prior that drives the animation.

A guidance looks at the rendered video ``X`` (``N×3×H×W`` in ``[0, 1]``) and returns
named losses whose gradients w.r.t. ``X`` carry the prior's signal (threestudio style):

``"sds"``
    Score distillation: the gradient w.r.t. the guidance's working space (VAE latents
    for the diffusion prior, pixels for the analytic prior) is ``w(t')(ε̂ − ε)``
    (or the exact negative score for an analytic density).
``"flow_score"``
    Only when a ``reference`` video ``X_{J^P}`` is given: the score term of the
    flow-matching loss ``‖score(X_J) − score(X_{J^P})‖²`` (docs/maths.md §6), evaluated at the
    SAME noise draw ``(t', ε)`` for both videos, with the reference side detached
    (it is the target). Identical videos give exactly zero.

The noise draw is explicit (:class:`NoiseDraw`) so that callers can share one draw
between several calls, and tests can check exactness.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Protocol, runtime_checkable

import torch
from torch import Tensor

Reduction = Literal["mean", "sum"]


@dataclass
class NoiseDraw:
    """One diffusion noise draw ``(t', ε)`` shared by the video and its reference.

    Attributes
    ----------
    timestep:
        ``()`` tensor. The diffusion time: an integer training timestep for a
        diffusers scheduler, or the noise standard deviation for analytic priors.
    noise:
        ``ε ~ N(0, I)``, shaped like the guidance's working space
        (``(1, C, N, h, w)`` latents for video SDS, ``(N, 3, H, W)`` for pixels).
    weight:
        ``()`` tensor, the SDS weight ``w(t')``.
    """

    timestep: Tensor
    noise: Tensor
    weight: Tensor

    def to(self, device: torch.device | str) -> NoiseDraw:
        """Return a copy of the draw on ``device`` (the noise keeps its dtype)."""
        return NoiseDraw(
            timestep=self.timestep.to(device),
            noise=self.noise.to(device),
            weight=self.weight.to(device),
        )


@dataclass
class GuidanceOutput:
    """What a guidance call returns.

    Attributes
    ----------
    losses:
        Named scalar losses (``()`` tensors) to be weighted and summed by the caller:
        ``"sds"`` always, ``"flow_score"`` when a reference was given.
    logs:
        Plain floats for logging (timestep, weight, loss values, diagnostics).
    tensors:
        Detached intermediate tensors (noise predictions, gradients) for debugging
        and tests; empty unless the implementation fills it. Never part of a loss.
    """

    losses: dict[str, Tensor]
    logs: dict[str, float]
    tensors: dict[str, Tensor] = field(default_factory=dict)


@runtime_checkable
class Guidance(Protocol):
    """A prior over videos that returns SDS and flow-score losses."""

    def draw_noise(self, video: Tensor, generator: torch.Generator | None = None) -> NoiseDraw:
        """Draw ``(t', ε)`` for a video of shape ``(N, 3, H, W)``."""
        ...

    def score(self, video: Tensor, draw: NoiseDraw) -> Tensor:
        """Score ``∇ log p_{t'}`` of the noised video at ``draw`` (working-space shape)."""
        ...

    def __call__(
        self,
        video: Tensor,
        reference: Tensor | None = None,
        draw: NoiseDraw | None = None,
        generator: torch.Generator | None = None,
    ) -> GuidanceOutput:
        """Losses for ``video`` ``(N, 3, H, W)`` in ``[0, 1]`` (and its ``reference``)."""
        ...


class _SurrogateGradient(torch.autograd.Function):
    """Loss whose gradient w.r.t. ``z`` is exactly ``grad / norm``.

    Mathematically ``0.5·‖z − sg(z − grad)‖² / norm`` (the DreamFusion / threestudio
    reparameterisation), but the backward returns ``grad / norm`` without the rounding
    of ``z − (z − grad)``, and the value is ``0.5·‖grad‖² / norm``.
    """

    @staticmethod
    def forward(ctx: torch.autograd.function.FunctionCtx, z: Tensor, grad: Tensor, norm: float) -> Tensor:  # type: ignore[override]
        scaled = grad.detach().to(z.dtype) / norm
        ctx.save_for_backward(scaled)
        return 0.5 * (grad.detach().to(z.dtype).square().sum() / norm)

    @staticmethod
    def backward(ctx: torch.autograd.function.FunctionCtx, grad_out: Tensor) -> tuple[Tensor, None, None]:  # type: ignore[override]
        (scaled,) = ctx.saved_tensors  # type: ignore[attr-defined]
        return grad_out * scaled, None, None


def surrogate_loss(z: Tensor, grad: Tensor, reduction: Reduction = "mean") -> Tensor:
    """Scalar loss with ``d loss / d z = grad / norm`` exactly.

    Parameters
    ----------
    z:
        Any-shaped tensor carrying autograd history (latents or pixels).
    grad:
        Same shape as ``z``: the gradient to apply (treated as a constant).
    reduction:
        ``"mean"``: ``norm = z.numel()`` (gradient per element ``grad / numel``, value
        ``0.5·mean(grad²)``); ``"sum"``: ``norm = 1`` (``d loss / d z = grad``, the
        DreamFusion convention for one video).

    Returns
    -------
    Tensor
        ``()`` loss ``0.5·‖grad‖² / norm``.
    """
    if grad.shape != z.shape:
        raise ValueError(f"gradient shape {tuple(grad.shape)} does not match {tuple(z.shape)}")
    norm = float(z.numel()) if reduction == "mean" else 1.0
    return _SurrogateGradient.apply(z, grad, norm)


def reduction_norm(reference: Tensor, reduction: Reduction) -> float:
    """Normaliser used by :func:`surrogate_loss` for a tensor shaped like ``reference``."""
    return float(reference.numel()) if reduction == "mean" else 1.0


def check_reference(video: Tensor, reference: Tensor | None) -> None:
    """Raise ``ValueError`` unless ``reference`` is ``None`` or shaped like ``video``."""
    if reference is not None and reference.shape != video.shape:
        raise ValueError(f"reference {tuple(reference.shape)} does not match video {tuple(video.shape)}")


def rng_device(generator: torch.Generator | None) -> torch.device:
    """Where a draw from ``generator`` is made: its own device, the CPU for the global RNG."""
    return generator.device if generator is not None else torch.device("cpu")
