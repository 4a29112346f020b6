"""Attention over a window of frames, and the token projections it is built from.

The temporal module's two attention networks (:class:`WindowAttention`) and their pieces:
:func:`separable_linear` and :func:`project` (a token's time and face context are
projected over the ``N + F`` rows of their parts, not over the ``N · F`` tokens), and the
banded causal attention of every frame over its window (:func:`banded_attention`; before
its out-projection, :func:`banded_values`).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from flexiclip.errors import FlexiClipError
from flexiclip.motion.addmm_into import addmm_into
from flexiclip.motion.banded_mixing import banded_mix

__all__ = ["Tokens", "WindowAttention", "banded_attention", "banded_values", "project", "separable_linear"]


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
    touches only the ``W`` tokens of each query), then the out-projection.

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
    out: Tensor = attention.out(banded_values(attention, tokens, window))
    return out


def banded_values(attention: WindowAttention, tokens: Tokens, window: int) -> Tensor:
    """:func:`banded_attention` before its out-projection: the mixed values, ``(N, F, key_dim)``
    (heads side by side), for a caller that folds the out-projection into its next layer."""
    q = attention.queries(tokens, 1.0 / math.sqrt(attention.head_dim))  # (N, F, H, d), scaled
    k, v = attention.keys_values(tokens)
    mixed: Tensor = banded_mix(q, k, v, window).flatten(-2)
    return mixed
