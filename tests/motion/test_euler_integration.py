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
