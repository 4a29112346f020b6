"""The Euler loop's hand-written backward: gradcheck in float64, and no graph in the loop."""

from __future__ import annotations

import pytest
import torch

from flexiclip.motion.euler_integration import euler_integrate


def _inputs(frames: int, faces: int = 3, heads: int = 2, head_dim: int = 2, hidden: int = 5,
            seed: int = 0) -> list[torch.Tensor]:
    g = torch.Generator().manual_seed(seed)

    def rand(*shape: int, scale: float = 1.0) -> torch.Tensor:
        return (scale * torch.randn(*shape, generator=g, dtype=torch.float64)).requires_grad_(True)

    width = heads * head_dim
    return [rand(frames, faces, heads, head_dim), rand(frames - 1, faces, 2 * width), rand(frames - 1, faces, hidden),
            rand(4, 2 * width), rand(width, hidden), rand(hidden, hidden), rand(hidden), rand(4, hidden, scale=3.0),
            rand(4)]


@pytest.mark.parametrize(("frames", "window"), [(6, 3), (5, 2), (4, 6)])
def test_gradients_match_finite_differences(frames: int, window: int) -> None:
    inputs = _inputs(frames, seed=frames + window)
    dtau = 1.0 / (frames - 1)

    def run(*tensors: torch.Tensor) -> torch.Tensor:
        return euler_integrate(*tensors, window=window, dtau=dtau)

    states = run(*inputs)
    assert states[0].abs().max() == 0 and states[1:].abs().max() > 1e-2  # x_0 = 0; the feedback is not tiny
    # Jacobian entries reach ~500 here; central differences are exact to ~1e-7 at this eps
    assert torch.autograd.gradcheck(run, tuple(inputs), eps=1e-6, atol=1e-5, rtol=1e-6)


def test_only_the_requested_gradients_are_computed() -> None:
    inputs = [t.detach() for t in _inputs(5)]
    inputs[4].requires_grad_(True)  # only the folded out-projection
    out = euler_integrate(*inputs, window=3, dtau=0.25)
    out.sum().backward()
    assert inputs[4].grad is not None and inputs[4].grad.abs().max() > 0
    assert all(t.grad is None for i, t in enumerate(inputs) if i != 4)


def _reference(q_frames: torch.Tensor, kv_frames: torch.Tensor, pre_frames: torch.Tensor, kv_state: torch.Tensor,
               fold: torch.Tensor, w2: torch.Tensor, b2: torch.Tensor, w3: torch.Tensor, b3: torch.Tensor,
               window: int, dtau: float) -> torch.Tensor:
    """The module doc's loop written out with plain autograd ops, token by token."""
    num_frames, num_faces, heads, head_dim = q_frames.shape
    current = q_frames.new_zeros(num_faces, 4)
    states, tokens = [current], []
    for t in range(1, num_frames):
        kv = (kv_frames[t - 1] + current @ kv_state).view(num_faces, 2, heads, head_dim)
        tokens.append(kv)
        seen = tokens[max(0, t - window + 1):t]  # the newest W − 1 tokens: s = t−W+1 … t−1
        scores = torch.stack([(kv_s[:, 0] * q_frames[t]).sum(-1) for kv_s in seen])  # (w, F, H)
        w = torch.exp(scores - scores.max(0).values) / torch.exp(scores - scores.max(0).values).sum(0)
        mixed = sum(w_s[..., None] * kv_s[:, 1] for w_s, kv_s in zip(w, seen))
        h1 = pre_frames[t - 1] + mixed.flatten(1) @ fold
        h2 = torch.nn.functional.silu(h1) @ w2.t() + b2
        current = current + dtau * (torch.nn.functional.silu(h2) @ w3.t() + b3)
        states.append(current)
    return torch.stack(states)


@pytest.mark.parametrize(("frames", "window", "dtau"), [(7, 3, 0.3), (5, 2, 0.25), (4, 6, 1.5), (6, 4, 0.1)])
def test_states_and_gradients_match_the_module_doc_loop(frames: int, window: int, dtau: float) -> None:
    """Every state and every input's gradient equal the plain loop's (float64), at any ``Δτ``."""
    inputs = _inputs(frames, faces=4, heads=2, head_dim=3, hidden=6, seed=10 * frames + window)
    weights = torch.randn(frames, 4, 4, dtype=torch.float64, generator=torch.Generator().manual_seed(window))
    fast = euler_integrate(*inputs, window=window, dtau=dtau)
    ref = _reference(*inputs, window=window, dtau=dtau)
    assert fast.shape == (frames, 4, 4) and fast.dtype == torch.float64
    assert torch.equal(fast[0], torch.zeros(4, 4, dtype=torch.float64))
    assert ref[1:].abs().min() > 1e-6  # no state that a mutant could match by being zero
    torch.testing.assert_close(fast, ref, rtol=1e-12, atol=1e-12)
    fast_grads = torch.autograd.grad((fast * weights).sum(), inputs)
    ref_grads = torch.autograd.grad((ref * weights).sum(), inputs)
    for index, (a, b) in enumerate(zip(fast_grads, ref_grads)):
        if index == 0 and window == 2:  # one token seen: its softmax weight is 1 whatever the query
            assert torch.equal(a, torch.zeros_like(a))
        else:
            assert b.abs().max() > 1e-3, index  # every input matters
        torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-10, msg=f"input {index}")


@pytest.mark.parametrize("which", range(9))
def test_each_input_alone_gets_its_gradient(which: int) -> None:
    """With one input requiring a gradient, it gets the full loop's gradient, and the backward
    computes no other (it returns ``None`` for the rest: not computed, not just discarded)."""
    inputs = [t.detach() for t in _inputs(6, seed=which)]
    alone = [t.clone().requires_grad_(i == which) for i, t in enumerate(inputs)]
    states = euler_integrate(*alone, window=3, dtau=0.2)
    assert states.grad_fn is not None
    with torch.no_grad():  # the node's own backward, before autograd drops what nobody asked for
        raw = states.grad_fn.apply(2 * states)
    assert [g is not None for g in raw] == [i == which for i in range(11)]
    states.pow(2).sum().backward()
    everything = [t.clone().requires_grad_(True) for t in inputs]
    (expected,) = torch.autograd.grad(_reference(*everything, window=3, dtau=0.2).pow(2).sum(), [everything[which]])
    grad = alone[which].grad
    assert grad is not None
    torch.testing.assert_close(grad, expected, rtol=1e-10, atol=1e-10)
    assert all(t.grad is None for i, t in enumerate(alone) if i != which)
