"""Temporal correction of the spatial Jacobians (the paper's pfODE, Sec. 3.3).

The temporal Jacobians ``J^R`` start at zero and follow the ODE
``dJ^R/dτ = f_R(J^P_0, C^P_W, C^R_{W−1}, τ)``, integrated with explicit Euler over
the frame times ``τ_t = t / (N − 1)``::

    J^R_0 = 0
    J^R_t = J^R_{t−1} + Δτ · f_R(J^P_0, C^P_W(t), C^R_{W−1}(t), τ_t),   Δτ = 1/(N−1)

* ``C^P_W(t)``: attention network #1 over the spatial Jacobians ``J^P_s`` of the
  ``W`` frames ``s = t−W+1 … t`` (fewer at the start of the clip).
* ``C^R_{W−1}(t)``: attention network #2 over the temporal Jacobians ``J^R_s`` of
  the ``W − 1`` frames ``s = t−W+1 … t−1`` (at ``t = 1`` only ``J^R_0 = 0``).
* ``f_R``: a 3-layer MLP.

So ``J^R_t`` depends on ``J^P_0 … J^P_t`` and on nothing later (causal). Everything
is per face: a face's tokens carry its Jacobian, a time encoding and a face
context (see :func:`face_context`), so faces in different parts of the drawing
can be corrected differently; all faces are processed as one batch and the only
Python loop is the Euler loop over frames (and, inside it, over the ``W − 1``
cached tokens). Everything that does not depend on ``J^R`` — both attentions'
queries, the context part of the temporal keys and values, ``f_R``'s first layer without
its ``C^R`` input (both attentions' out-projections folded in) — is computed for all frames
before the loop (the last two in their per-face, per-frame and ``C^P`` parts, summed inside
the loop), so each Euler step only does ``J^R`` work. The loop
itself is one autograd node with a hand-written backward
(:func:`~flexiclip.motion.euler_integration.euler_integrate`). Gradients flow through the
whole integration and the correction is never rescaled to a fixed norm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor, nn

from flexiclip.errors import FlexiClipError
from flexiclip.motion.euler_integration import FirstLayer, TokenParts, euler_integrate
from flexiclip.motion.temporal_features import face_context, face_context_dim, time_features
from flexiclip.motion.window_attention import WindowAttention, banded_attention, banded_values

__all__ = [
    "TemporalConfig",
    "WindowAttention",
    "TemporalCorrection",
    "banded_attention",
    "banded_values",
    "face_context",
    "face_context_dim",
    "time_features",
]


@dataclass
class TemporalConfig:
    """Configuration of :class:`TemporalCorrection`.

    Attributes
    ----------
    window : int
        ``W``: frames seen by the spatial attention (the temporal attention sees
        ``W − 1``). Default 4. Must be at least 2.
    key_dim : int
        Width of queries, keys, values and of the attention outputs ``C^P``,
        ``C^R`` (paper: 32).
    num_heads : int
        Attention heads (paper: 2); must divide ``key_dim``.
    hidden : int
        Hidden width of the 3-layer MLP ``f_R`` (default 64).
    time_frequencies : int
        ``K`` in the time encoding ``(τ, sin 2πkτ, cos 2πkτ)_{k=1..K}`` (default 2).
    context_frequencies : int
        Fourier frequencies of the face centroid in :func:`face_context`
        (default 3); fixes the expected context width.
    init_scale : float
        Factor applied to PyTorch's default initialisation of ``f_R``'s last
        layer (default 0.01): ``J^R`` starts near zero, yet every parameter of
        both attention networks and of ``f_R`` gets a gradient.
    enabled : bool
        ``False`` is the paper's "w/o temporal Jacobian" ablation: the module
        returns exact zeros.
    """

    window: int = 4
    key_dim: int = 32
    num_heads: int = 2
    hidden: int = 64
    time_frequencies: int = 2
    context_frequencies: int = 3
    init_scale: float = 1e-2
    enabled: bool = True


class TemporalCorrection(nn.Module):
    """Temporal Jacobians ``J^R`` from the spatial Jacobians ``J^P`` (pfODE).

    Parameters
    ----------
    config : TemporalConfig
        Sizes, window and initialisation.
    context_dim : int | None
        Width ``C`` of the face context passed to :meth:`forward`; ``None``
        means :func:`face_context_dim` of ``config.context_frequencies``.

    Notes
    -----
    Spatial token of face ``f`` at frame ``s``: ``[vec(J^P_s − I), time(τ_s), ctx_f]``;
    temporal token: ``[vec(J^R_s), time(τ_s), ctx_f]``. Both attention networks
    query with the spatial token of the current frame ``t``. ``f_R`` takes
    ``[vec(J^P_0 − I), C^P_W(t), C^R_{W−1}(t), time(τ_t), ctx_f]``.
    """

    def __init__(self, config: TemporalConfig, context_dim: int | None = None) -> None:
        super().__init__()
        if config.window < 2:
            raise FlexiClipError(f"temporal window must be at least 2 frames, got {config.window}")
        self.config = config
        self.context_dim = int(
            context_dim if context_dim is not None else face_context_dim(config.context_frequencies)
        )
        time_dim = 1 + 2 * config.time_frequencies
        token_dim = 4 + time_dim + self.context_dim
        heads = config.num_heads
        self.spatial_attention = WindowAttention(token_dim, token_dim, config.key_dim, heads)
        self.temporal_attention = WindowAttention(token_dim, token_dim, config.key_dim, heads)
        rate_in = 4 + 2 * config.key_dim + time_dim + self.context_dim
        last = nn.Linear(config.hidden, 4)
        self.rate = nn.Sequential(
            nn.Linear(rate_in, config.hidden),
            nn.SiLU(),
            nn.Linear(config.hidden, config.hidden),
            nn.SiLU(),
            last,
        )
        with torch.no_grad():
            last.weight.mul_(config.init_scale)
            last.bias.mul_(config.init_scale)

    def forward(self, jac_spatial: Tensor, face_context: Tensor) -> Tensor:
        """Integrate the temporal Jacobians.

        Parameters
        ----------
        jac_spatial : Tensor
            ``(N, F, 2, 2)`` spatial Jacobians ``J^P`` of every frame.
        face_context : Tensor
            ``(F, C)`` per-face context (see :func:`face_context`).

        Returns
        -------
        Tensor
            ``(N, F, 2, 2)`` temporal Jacobians ``J^R``, in the dtype and on the
            device of ``jac_spatial`` (the module's parameters must share them);
            ``J^R_0`` is exactly zero, and everything is zero when ``config.enabled``
            is ``False`` or ``N = 1``.
        """
        if jac_spatial.ndim != 4 or jac_spatial.shape[2:] != (2, 2):
            raise ValueError(f"jac_spatial must be (N, F, 2, 2), got {tuple(jac_spatial.shape)}")
        num_frames, num_faces = jac_spatial.shape[:2]
        if face_context.shape != (num_faces, self.context_dim):
            raise ValueError(
                f"face_context must be ({num_faces}, {self.context_dim}), "
                f"got {tuple(face_context.shape)}"
            )
        if not self.config.enabled or num_frames == 1:
            return torch.zeros_like(jac_spatial)
        dtype, device = jac_spatial.dtype, jac_spatial.device
        window = self.config.window
        tau = torch.arange(num_frames, dtype=dtype, device=device) / (num_frames - 1)
        dtau = 1.0 / (num_frames - 1)
        time = time_features(tau, self.config.time_frequencies)  # (N, E)
        eye = torch.eye(2, dtype=dtype, device=device)
        # the spatial tokens [vec(J^P − I), time, face context] (N, F, D), in three parts: the context's
        # products are over N + F rows (separable_linear), and nothing computes a gradient for its columns
        spatial_tokens = ((jac_spatial - eye).flatten(2), time, face_context)

        # Attention #1 does not depend on J^R: all frames at once, frame t seeing
        # frames t−W+1 … t (a banded causal window, see banded_attention). C^P is its mixed values'
        # out-projection, which only f_R's first layer reads: it is folded into that layer's C^P
        # columns below, as attention #2's is into its C^R columns.
        spatial = self.spatial_attention
        mixed_spatial = banded_values(spatial, spatial_tokens, window)  # (N, F, K): C^P before spatial.out

        # Everything of attention #2 and f_R that does not depend on J^R, batched over
        # frames: the queries (scaled by 1/sqrt(d)), the context part of the temporal
        # keys and values, and f_R's first layer without its C^R input, into which the
        # attention's out-projection is folded. The Euler loop only does J^R work.
        temporal, first = self.temporal_attention, self.rate[0]
        assert isinstance(first, nn.Linear)  # f_R's first layer (for the type checker)
        key_dim, head_dim = self.config.key_dim, temporal.head_dim
        time_dim = time.shape[1]
        q_frames = temporal.queries(spatial_tokens, 1.0 / math.sqrt(head_dim))  # (N, F, H, d), scaled
        kv_weight = torch.cat((temporal.key.weight, temporal.value.weight), dim=0)  # (2K, 4 + E + C)
        kv_bias = torch.cat((temporal.value.bias.new_zeros(key_dim), temporal.value.bias))
        kv_state, kv_time, kv_face = kv_weight.split((4, time_dim, self.context_dim), dim=1)
        # the tokens' J^R-free part in its parts: the face context per face, the time per frame
        tokens = TokenParts(per_face=nn.functional.linear(face_context, kv_face),
                            per_frame=nn.functional.linear(time[:-1], kv_time, kv_bias))
        w_j0, w_spatial, w_temporal, w_time, w_face = first.weight.split(
            (4, key_dim, key_dim, time_dim, self.context_dim), dim=1)
        j0 = (jac_spatial[0] - eye).flatten(1)  # (F, 4)
        # f_R's first layer without C^R, in its parts: J^P_0 and the face context per face, the time
        # per frame, C^P per frame and face; the loop sums them (no (N-1, F, hidden) tensor out here)
        bias = first.bias + w_temporal @ temporal.out.bias + w_spatial @ spatial.out.bias
        pre = FirstLayer(per_face=nn.functional.linear(face_context, w_face) + nn.functional.linear(j0, w_j0),
                         per_frame=nn.functional.linear(time[1:], w_time, bias),
                         context=mixed_spatial[1:], weight=w_spatial @ spatial.out.weight)
        fold = (w_temporal @ temporal.out.weight).t()  # (K, hidden)
        second, last = self.rate[2], self.rate[4]
        assert isinstance(second, nn.Linear) and isinstance(last, nn.Linear)
        # the Euler loop itself: one autograd node with a hand-written backward
        states = euler_integrate(q_frames, tokens, pre, kv_state.t(), fold, second.weight, second.bias,
                                 last.weight, last.bias, window, dtau)
        return states.view(num_frames, num_faces, 2, 2)
