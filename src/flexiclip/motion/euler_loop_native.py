"""The Euler loop of :mod:`flexiclip.motion.euler_integration` with its elementwise passes in C.

The step's matrix products stay torch's (the BLAS); the temporal attention over the newest
``W − 1`` tokens and the SiLUs (with their derivatives from the saved sigmoid) are one C
pass each (:mod:`flexiclip.native.euler_steps`) instead of a handful of torch passes over
``(F, 64)`` tensors. Same values as the torch loop to float rounding (the float32 ``exp`` is
a polynomial of about 2 ulp); used by :func:`~flexiclip.motion.euler_integration.euler_integrate`.

Memory traffic is what these passes wait on, so the loop keeps no ``(N−1, F, hidden)`` tensor
it can do without: the SiLUs' outputs and sigmoids go into ``(F, hidden)`` scratches (the
backward recomputes them from the saved inputs), and the weight gradients are added up
step by step in the reversed loop, while that step's activations and gradients are still in
cache, instead of as products over all frames afterwards. Against the batched products this
saved 28 of the loop's 135 ms (fresh in-process pairs at 24 frames and 1816 faces, on a
loaded host), although each step's products are smaller.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import Tensor

from flexiclip.native.euler_steps import EulerSteps

__all__ = ["NativeGrads", "backward_native", "forward_native"]


def forward_native(steps: EulerSteps, q_frames: Tensor, kv_frames: Tensor, pre_frames: Tensor, kv_state: Tensor,
                   fold: Tensor, w2: Tensor, b2: Tensor, w3: Tensor, b3: Tensor, window: int,
                   dtau: float, overwrite: bool = False) -> tuple[Tensor, tuple[Tensor, ...]]:
    """``(states (N, F, 4), saved)``: the loop forward, and what :func:`backward_native` needs.

    Of the SiLUs only the inputs are kept: their outputs and sigmoids go into ``(F, hidden)``
    scratches, in cache for the next product, and the backward recomputes them. With
    ``overwrite`` the tokens and ``h1`` are computed in place in ``kv_frames`` and
    ``pre_frames`` (contiguous), which saves copying them first.
    """
    num_frames, num_faces, heads, head_dim = q_frames.shape
    q = q_frames.contiguous()
    states = q.new_zeros(num_frames, num_faces, 4)
    # the tokens and h1 are computed in place, in the inputs themselves (overwrite: aliases outside
    # autograd, which saves them as the loop's own tensors) or in one copy of each
    kv_all = (kv_frames.detach() if overwrite else kv_frames.clone(memory_format=torch.contiguous_format)).view(
        num_frames - 1, num_faces, 2, heads, head_dim)
    h1_all = pre_frames.detach() if overwrite else pre_frames.clone(memory_format=torch.contiguous_format)
    h2_all = torch.empty_like(h1_all)
    activation, sigmoid = (h1_all.new_empty(h1_all.shape[1:]) for _ in range(2))  # of the current step's SiLU
    mixed_all = q.new_empty(num_frames - 1, num_faces, heads * head_dim)
    weights = q.new_empty(num_frames - 1, num_faces, heads, window - 1)
    # a 4-column product runs several times faster transposed on the CPU's BLAS (see addmm_into)
    w2_t, b3_col = w2.t(), b3[:, None]
    current = states[0]
    for t in range(1, num_frames):
        i, s0 = t - 1, max(0, t - window + 1)
        kv_all[i].view(num_faces, -1).addmm_(current, kv_state)
        steps.attend(q[t], kv_all[s0:t], mixed_all[i], weights[i])
        h1 = h1_all[i].addmm_(mixed_all[i], fold)
        h2 = torch.addmm(b2, steps.silu(h1, activation, sigmoid), w2_t, out=h2_all[i])
        rate = torch.addmm(b3_col, w3, steps.silu(h2, activation, sigmoid).t()).t()
        current = torch.add(current, rate, alpha=dtau, out=states[t])
    return states, (q, kv_all, mixed_all, h1_all, h2_all, weights)


class NativeGrads(NamedTuple):
    """What :func:`backward_native` returns: the data gradients and the loop's weight gradients."""

    d_q: Tensor  #: (N, F, H, d)
    d_kv: Tensor  #: (N−1, F, 2·H·d)
    d_pre: Tensor  #: (N−1, F, hidden)
    d_fold: Tensor  #: (H·d, hidden)
    d_w2: Tensor  #: (hidden, hidden)
    d_b2: Tensor  #: (hidden,)
    d_w3: Tensor  #: (4, hidden)
    d_rate: Tensor  #: (N−1, F, 4), Δτ times the states' gradient at each step (b3's, summed)


def backward_native(steps: EulerSteps, grad_states: Tensor, saved: tuple[Tensor, ...], kv_state: Tensor,
                    fold: Tensor, w2: Tensor, w3: Tensor, window: int, dtau: float) -> NativeGrads:
    """The loop reversed, with the weight gradients of ``fold``, ``w2``, ``b2`` and ``w3`` added up
    step by step, while each step's activations and gradients are in cache (none of them is
    kept for all frames but ``d_pre``, which is returned); ``kv_state``'s is the caller's."""
    q, kv_all, mixed_all, h1_all, h2_all, weights = saved
    num_frames, num_faces = q.shape[:2]
    hidden = h1_all.shape[-1]
    grad_states = grad_states.contiguous()
    # each token's gradient is written (not added) when the reversed loop first reaches it, so d_kv
    # needs no zeroing pass; d_q[t] is written by step t, so only row 0 is zeroed
    d_kv, d_q = torch.empty_like(kv_all), torch.empty_like(q)
    d_q[0].zero_()
    d_h1 = torch.empty_like(h1_all)
    d_rate = grad_states.new_empty(num_frames - 1, num_faces, 4)
    scratch, d_h2, activation, sigmoid = (h1_all.new_empty(num_faces, hidden) for _ in range(4))
    d_mixed = q.new_empty(num_faces, q.shape[2] * q.shape[3])
    d_b2 = torch.zeros(hidden, dtype=torch.float64)  # summed in the SiLU derivative's pass
    d_fold, d_w2, d_w3 = fold.new_zeros(fold.shape), w2.new_zeros(w2.shape), w3.new_zeros(w3.shape)
    fold_t = fold.t()
    gx = grad_states[num_frames - 1]
    for t in range(num_frames - 1, 0, -1):  # gx: the whole gradient of x_t
        i, s0 = t - 1, max(0, t - window + 1)
        # the last step is the first to use its tokens s0 … t − 1; an earlier step's oldest token s0
        # is new to the loop (and none when the window reaches back past token 0)
        fresh = t - s0 if t == num_frames - 1 else int(t - window + 1 >= 0)
        dr = torch.mul(gx, dtau, out=d_rate[i])
        # the forward's SiLU(h2) and its sigmoid again (the same C pass: the same values)
        d_w3.addmm_(dr.t(), steps.silu(h2_all[i], activation, sigmoid))
        steps.silu_backward_sum(torch.mm(dr, w3, out=scratch), h2_all[i], sigmoid, d_h2, d_b2)
        d_w2.addmm_(d_h2.t(), steps.silu(h1_all[i], activation, sigmoid))
        steps.silu_backward(torch.mm(d_h2, w2, out=scratch), h1_all[i], sigmoid, d_h1[i])
        d_fold.addmm_(mixed_all[i].t(), d_h1[i])
        torch.mm(d_h1[i], fold_t, out=d_mixed)
        steps.attend_backward(q[t], kv_all[s0:t], weights[i], d_mixed, d_kv[s0:t], d_q[t], fresh)
        # token t − 1 (made from x_{t−1}) has all its gradient now: steps t … t+W−2 used it
        gx = torch.addmm((gx + grad_states[i]).t(), kv_state, d_kv[i].view(num_faces, -1).t()).t()
    return NativeGrads(d_q, d_kv.view(num_frames - 1, num_faces, -1), d_h1, d_fold, d_w2, d_b2.to(d_w2.dtype),
                       d_w3, d_rate)
