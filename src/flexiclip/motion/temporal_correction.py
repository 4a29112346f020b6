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
its ``C^R`` input (the attention's out-projection folded in) — is computed for all frames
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
from flexiclip.motion.banded_mixing import banded_mix
from flexiclip.motion.euler_integration import FirstLayer, TokenParts, euler_integrate
from flexiclip.motion.addmm_into import addmm_into
from flexiclip.motion.temporal_features import face_context, face_context_dim, time_features

__all__ = [
    "TemporalConfig",
    "WindowAttention",
    "TemporalCorrection",
    "banded_attention",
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


#: Tokens ``(N, F, D)``, or three parts ``(state (N, F, S), time (N, E), face (F, C))``: the token of
#: frame ``n`` and face ``f`` is ``[state[n, f], time[n], face[f]]``, time and face constants (see
#: :func:`project`).
Tokens = Tensor | tuple[Tensor, Tensor, Tensor]


def separable_linear(time: Tensor, face: Tensor, weight_time: Tensor, weight_face: Tensor,
                     bias: Tensor | None = None, face_extra: Tensor | None = None) -> Tensor:
    """``linear(cat(time[n], face[f]), [W_t, W_f], b)`` for every frame ``n`` and face ``f``.

    A product over the ``N + F`` rows of the two parts, broadcast to ``(N, F, out)``,
    instead of one over the ``N · F`` rows of their concatenation: the token context is
    a frame's time encoding beside a face's context, so its projections (and their weight
    gradients, sums over the broadcast) cost ``1/F`` and ``1/N`` of the dense ones.

    Parameters
    ----------
    time : Tensor
        ``(N, E)`` per-frame features.
    face : Tensor
        ``(F, C)`` per-face features.
    weight_time, weight_face : Tensor
        ``(out, E)`` and ``(out, C)``: the layer's columns of each part.
    bias : Tensor, optional
        ``(out,)``.
    face_extra : Tensor, optional
        ``(F, out)`` added to every frame (another per-face term).

    Returns
    -------
    Tensor
        ``(N, F, out)``, contiguous.
    """
    per_face = nn.functional.linear(face, weight_face)
    if face_extra is not None:
        per_face = per_face + face_extra
    # (this operand order is the faster broadcast on the CPU: 0.31 against 0.77 ms at (23, 1816, 64))
    return per_face[None, :, :] + nn.functional.linear(time, weight_time, bias)[:, None, :]


def project(layer: nn.Linear, tokens: Tokens, scale: float = 1.0) -> Tensor:
    """``scale · layer(tokens)``; of three parts ``(state, time, face)``, without their concatenation.

    ``scale`` multiplies the layer's weights and bias (a few dozen numbers) rather than the
    ``(N, F, out)`` result: one pass over it less, forward and backward.

    ``layer(cat(state, time, face))`` equals ``state · W_sᵀ + (time · W_tᵀ + b) + face · W_fᵀ``,
    the last two by :func:`separable_linear`. With time and face constants, autograd computes
    no gradient for their columns: the temporal module's tokens are 4 columns of ``J`` and 20
    of time and face context, so their projections' input gradient is a sixth of the full one,
    and the context's product is over ``N + F`` rows instead of ``N · F``.
    """
    weight = layer.weight if scale == 1.0 else layer.weight * scale
    bias = layer.bias if layer.bias is None or scale == 1.0 else layer.bias * scale
    if isinstance(tokens, Tensor):
        return nn.functional.linear(tokens, weight, bias)
    state, time, face = tokens
    w_state, w_time, w_face = weight.split((state.shape[-1], time.shape[-1], face.shape[-1]), dim=1)
    # the state's product added into the fresh context projection (addmm_into: a 4-column x)
    return addmm_into(separable_linear(time, face, w_time, w_face, bias), state, w_state)


class WindowAttention(nn.Module):
    """Multi-head attention of queries over a (masked) window of tokens.

    Queries have a bias; keys have none, because a key bias adds the same
    score to every token, cancels in the softmax and would never receive a
    gradient. Uses :func:`torch.nn.functional.scaled_dot_product_attention`
    (scores scaled by ``1/sqrt(d)``).

    Parameters
    ----------
    query_dim, token_dim : int
        Widths of the raw query and token features.
    key_dim : int
        Width of queries, keys, values and of the output.
    num_heads : int
        Heads ``H``; ``key_dim`` is split evenly, ``d = key_dim / H`` each.
    """

    def __init__(self, query_dim: int, token_dim: int, key_dim: int, num_heads: int) -> None:
        super().__init__()
        if key_dim % num_heads != 0:
            raise FlexiClipError(f"key_dim {key_dim} is not divisible by num_heads {num_heads}")
        self.num_heads = num_heads
        self.head_dim = key_dim // num_heads
        self.query = nn.Linear(query_dim, key_dim)
        self.key = nn.Linear(token_dim, key_dim, bias=False)
        self.value = nn.Linear(token_dim, key_dim)
        self.out = nn.Linear(key_dim, key_dim)

    def queries(self, query: Tokens, scale: float = 1.0) -> Tensor:
        """``(..., query_dim)`` (or its three parts, see :func:`project`) → ``(..., H, d)``, times ``scale``."""
        heads: Tensor = project(self.query, query, scale).unflatten(-1, (self.num_heads, self.head_dim))
        return heads

    def keys_values(self, tokens: Tokens) -> tuple[Tensor, Tensor]:
        """``(..., token_dim)`` (or its three parts) → keys and values, each ``(..., H, d)``."""
        shape = (self.num_heads, self.head_dim)
        return project(self.key, tokens).unflatten(-1, shape), project(self.value, tokens).unflatten(-1, shape)

    def attend(self, q: Tensor, k: Tensor, v: Tensor, mask: Tensor | None = None) -> Tensor:
        """Attention from projected inputs.

        Parameters
        ----------
        q : Tensor
            ``(B, H, L, d)`` queries.
        k, v : Tensor
            ``(B, H, S, d)`` keys and values.
        mask : Tensor | None
            ``(L, S)`` bool, ``True`` where query ``l`` may see token ``s``; at
            least one ``True`` per row. ``None``: every token is visible.

        Returns
        -------
        Tensor
            ``(B, L, key_dim)``.
        """
        mixed = nn.functional.scaled_dot_product_attention(q, k, v, attn_mask=mask)
        out: Tensor = self.out(mixed.transpose(1, 2).flatten(-2))
        return out

    def attend_one(self, q: Tensor, k: Tensor, v: Tensor) -> Tensor:
        """Attention of a single query per batch row over a few tokens, unmasked.

        Same maths as :meth:`attend` with ``L = 1``, written with elementwise
        products: for a handful of tokens this is several times faster on the
        CPU than the fused kernel, which matters inside the Euler loop.

        Parameters
        ----------
        q : Tensor
            ``(B, H, d)`` queries.
        k, v : Tensor
            ``(B, H, S, d)`` keys and values.

        Returns
        -------
        Tensor
            ``(B, key_dim)``.
        """
        scores = (q.unsqueeze(-2) * k).sum(-1) / math.sqrt(self.head_dim)  # (B, H, S)
        weights = torch.softmax(scores, dim=-1)
        mixed = (weights.unsqueeze(-1) * v).sum(-2)  # (B, H, d)
        out: Tensor = self.out(mixed.flatten(-2))
        return out

    def forward(self, query: Tensor, tokens: Tensor, mask: Tensor | None = None) -> Tensor:
        """Attention of ``query (B, L, query_dim)`` over ``tokens (B, S, token_dim)``.

        ``mask`` is ``(L, S)`` bool or ``None`` (see :meth:`attend`); returns
        ``(B, L, key_dim)``.
        """
        k, v = self.keys_values(tokens)
        q = self.queries(query)
        return self.attend(q.transpose(1, 2), k.transpose(1, 2), v.transpose(1, 2), mask)


def banded_attention(attention: WindowAttention, tokens: Tokens, window: int) -> Tensor:
    """Causal attention of frame ``t`` over the tokens of frames ``t − W + 1 … t`` (fewer at first).

    :meth:`WindowAttention.forward` with a banded causal mask: the projections, then
    :func:`~flexiclip.motion.banded_mixing.banded_mix` (a C kernel on the CPU that
    touches only the ``W`` tokens of each query).

    Parameters
    ----------
    attention : WindowAttention
        Projections and heads.
    tokens : Tensor or tuple of Tensor
        ``(N, F, D)`` tokens of ``N`` frames and ``F`` faces (query and token widths equal),
        or their three parts (:func:`project`).
    window : int
        ``W ≥ 1`` frames seen by each query.

    Returns
    -------
    Tensor
        ``(N, F, key_dim)``.
    """
    q = attention.queries(tokens, 1.0 / math.sqrt(attention.head_dim))  # (N, F, H, d), scaled
    k, v = attention.keys_values(tokens)
    out: Tensor = attention.out(banded_mix(q, k, v, window).flatten(-2))
    return out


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
        # frames t−W+1 … t (a banded causal window, see banded_attention).
        c_spatial = banded_attention(self.spatial_attention, spatial_tokens, window)  # (N, F, K)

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
        pre = FirstLayer(per_face=nn.functional.linear(face_context, w_face) + nn.functional.linear(j0, w_j0),
                         per_frame=nn.functional.linear(time[1:], w_time, first.bias + w_temporal @ temporal.out.bias),
                         context=c_spatial[1:], weight=w_spatial)
        fold = (w_temporal @ temporal.out.weight).t()  # (K, hidden)
        second, last = self.rate[2], self.rate[4]
        assert isinstance(second, nn.Linear) and isinstance(last, nn.Linear)
        # the Euler loop itself: one autograd node with a hand-written backward
        states = euler_integrate(q_frames, tokens, pre, kv_state.t(), fold, second.weight, second.bias,
                                 last.weight, last.bias, window, dtau)
        return states.view(num_frames, num_faces, 2, 2)
