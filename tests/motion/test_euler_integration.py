"""The Euler loop's hand-written backward: gradcheck in float64, and no graph in the loop."""

from __future__ import annotations

import pytest
import torch

from flexiclip.motion.euler_integration import FirstLayer, TokenParts, euler_integrate
from tests._support.native import require_kernel

#: The inputs of :func:`run`, in order: q, the tokens' two parts (per face, per frame), the first
#: layer's four parts (per face, per frame, C^P, its weight), kv_state, fold, w2, b2, w3, b3.
NAMES = ("q", "kv_face", "kv_frame", "per_face", "per_frame", "context", "weight", "kv_state", "fold", "w2", "b2",
         "w3", "b3")


def run(*tensors: torch.Tensor, **options: object) -> torch.Tensor:
    """:func:`euler_integrate` of the thirteen tensors of :data:`NAMES`."""
    return euler_integrate(tensors[0], TokenParts(*tensors[1:3]), FirstLayer(*tensors[3:7]), *tensors[7:],
                           **options)  # type: ignore[arg-type]


@pytest.fixture(params=["torch", "native"])
def backend(request: pytest.FixtureRequest) -> str:
    """Each test runs on the torch loop and on the C one (``euler_loop.c``)."""
    if request.param == "native":
        require_kernel("euler_loop")
    return str(request.param)


def _inputs(frames: int, faces: int = 3, heads: int = 2, head_dim: int = 2, hidden: int = 5,
            seed: int = 0, spread: float = 1.0) -> list[torch.Tensor]:
    g = torch.Generator().manual_seed(seed)

    def rand(*shape: int, scale: float = 1.0) -> torch.Tensor:
        return (spread * scale * torch.randn(*shape, generator=g, dtype=torch.float64)).requires_grad_(True)

    width = heads * head_dim
    # the first layer's parts scaled so that their sum has about unit variance, as one input had
    return [rand(frames, faces, heads, head_dim), rand(faces, 2 * width, scale=0.7),
            rand(frames - 1, 2 * width, scale=0.7), rand(faces, hidden, scale=0.6),
            rand(frames - 1, hidden, scale=0.6), rand(frames - 1, faces, width), rand(hidden, width, scale=0.25),
            rand(4, 2 * width), rand(width, hidden), rand(hidden, hidden), rand(hidden), rand(4, hidden, scale=3.0),
            rand(4)]


@pytest.mark.parametrize(("frames", "window"), [(6, 3), (5, 2), (4, 6)])
def test_gradients_match_finite_differences(frames: int, window: int, backend: str) -> None:
    inputs = _inputs(frames, seed=frames + window)
    dtau = 1.0 / (frames - 1)

    def integrate(*tensors: torch.Tensor) -> torch.Tensor:
        return run(*tensors, window=window, dtau=dtau, backend=backend)

    states = integrate(*inputs)
    assert states[0].abs().max() == 0 and states[1:].abs().max() > 1e-2  # x_0 = 0; the feedback is not tiny
    # Jacobian entries reach ~500 here; central differences are exact to ~1e-7 at this eps
    assert torch.autograd.gradcheck(integrate, tuple(inputs), eps=1e-6, atol=1e-5, rtol=1e-6)


def test_only_the_requested_gradients_are_computed(backend: str) -> None:
    inputs = [t.detach() for t in _inputs(5)]
    fold = NAMES.index("fold")
    inputs[fold].requires_grad_(True)  # only the folded out-projection
    out = run(*inputs, window=3, dtau=0.25, backend=backend)
    out.sum().backward()
    assert inputs[fold].grad is not None and inputs[fold].grad.abs().max() > 0
    assert all(t.grad is None for i, t in enumerate(inputs) if i != fold)


def _reference(q_frames: torch.Tensor, kv_face: torch.Tensor, kv_frame: torch.Tensor, per_face: torch.Tensor,
               per_frame: torch.Tensor,
               context: torch.Tensor, weight: torch.Tensor, kv_state: torch.Tensor, fold: torch.Tensor,
               w2: torch.Tensor, b2: torch.Tensor, w3: torch.Tensor, b3: torch.Tensor, window: int,
               dtau: float) -> torch.Tensor:
    """The module doc's loop written out with plain autograd ops, token by token."""
    num_frames, num_faces, heads, head_dim = q_frames.shape
    current = q_frames.new_zeros(num_faces, 4)
    states, tokens = [current], []
    for t in range(1, num_frames):
        kv = (kv_face + kv_frame[t - 1] + current @ kv_state).view(num_faces, 2, heads, head_dim)
        tokens.append(kv)
        seen = tokens[max(0, t - window + 1):t]  # the newest W − 1 tokens: s = t−W+1 … t−1
        scores = torch.stack([(kv_s[:, 0] * q_frames[t]).sum(-1) for kv_s in seen])  # (w, F, H)
        w = torch.exp(scores - scores.max(0).values) / torch.exp(scores - scores.max(0).values).sum(0)
        mixed = sum(w_s[..., None] * kv_s[:, 1] for w_s, kv_s in zip(w, seen))
        h1 = per_face + per_frame[t - 1] + context[t - 1] @ weight.t() + mixed.flatten(1) @ fold
        h2 = torch.nn.functional.silu(h1) @ w2.t() + b2
        current = current + dtau * (torch.nn.functional.silu(h2) @ w3.t() + b3)
        states.append(current)
    return torch.stack(states)


def _atol(index: int, expected: torch.Tensor) -> float:
    """The absolute tolerance of input ``index``'s float64 gradient: 1e-12 of the gradient's largest
    entry (the states reach 1e4 at Δτ = 1.5), at least 1e-10; for the queries 1e-9 of it, at least
    1e-9. Where a face's softmax saturates (w ≈ 1), ``d score = w (d w − Σ w d w)`` is a
    difference of nearly equal numbers, which the loops round differently."""
    scale = float(expected.abs().max())
    return max(1e-9, 1e-9 * scale) if index == 0 else max(1e-10, 1e-12 * scale)


#: (faces, heads, head_dim, hidden, spread): widths below the C code's vectors (its one-number
#: columns), and (37 faces: two blocks of 16 and 5 more) multiples of them (its register-blocked
#: products), with smaller weights (wider layers of unit weights blow the states up to 1e12)
SIZES = [(4, 2, 3, 6, 1.0), (37, 2, 8, 16, 0.4)]


@pytest.mark.parametrize("sizes", SIZES)
@pytest.mark.parametrize(("frames", "window", "dtau"), [(7, 3, 0.3), (5, 2, 0.25), (4, 6, 1.5), (6, 4, 0.1)])
def test_states_and_gradients_match_the_module_doc_loop(frames: int, window: int, dtau: float,
                                                        sizes: tuple[int, int, int, int, float], backend: str) -> None:
    """Every state and every input's gradient equal the plain loop's (float64), at any ``Δτ``."""
    faces, heads, head_dim, hidden, spread = sizes
    inputs = _inputs(frames, faces=faces, heads=heads, head_dim=head_dim, hidden=hidden, seed=10 * frames + window,
                     spread=spread)
    weights = torch.randn(frames, faces, 4, dtype=torch.float64, generator=torch.Generator().manual_seed(window))
    fast = run(*inputs, window=window, dtau=dtau, backend=backend)
    ref = _reference(*inputs, window=window, dtau=dtau)
    assert fast.shape == (frames, faces, 4) and fast.dtype == torch.float64
    assert torch.equal(fast[0], torch.zeros(faces, 4, dtype=torch.float64))
    assert ref[1:].abs().min() > 1e-6  # no state that a mutant could match by being zero
    torch.testing.assert_close(fast, ref, rtol=1e-12, atol=1e-12)
    fast_grads = torch.autograd.grad((fast * weights).sum(), inputs)
    ref_grads = torch.autograd.grad((ref * weights).sum(), inputs)
    for index, (a, b) in enumerate(zip(fast_grads, ref_grads)):
        if index == 0 and window == 2:  # one token seen: its softmax weight is 1 whatever the query
            assert torch.equal(a, torch.zeros_like(a))
        else:
            assert b.abs().max() > 1e-3, index  # every input matters
        torch.testing.assert_close(a, b, rtol=1e-10, atol=_atol(index, b), msg=f"input {index}")


@pytest.mark.parametrize("which", range(len(NAMES)))
def test_each_input_alone_gets_its_gradient(which: int, backend: str) -> None:
    """With one input requiring a gradient, it gets the full loop's gradient, and the backward
    computes no other (it returns ``None`` for the rest: not computed, not just discarded)."""
    inputs = [t.detach() for t in _inputs(6, seed=which)]
    alone = [t.clone().requires_grad_(i == which) for i, t in enumerate(inputs)]
    states = run(*alone, window=3, dtau=0.2, backend=backend)
    assert states.grad_fn is not None
    with torch.no_grad():  # the node's own backward, before autograd drops what nobody asked for
        raw = states.grad_fn.apply(2 * states)
    if backend == "native":  # one node of the 13 tensors and 3 settings
        assert [g is not None for g in raw] == [i == which for i in range(16)]
    states.pow(2).sum().backward()
    everything = [t.clone().requires_grad_(True) for t in inputs]
    (expected,) = torch.autograd.grad(_reference(*everything, window=3, dtau=0.2).pow(2).sum(), [everything[which]])
    grad = alone[which].grad
    assert grad is not None
    torch.testing.assert_close(grad, expected, rtol=1e-10, atol=_atol(which, expected))
    assert all(t.grad is None for i, t in enumerate(alone) if i != which)


def _float32_inputs(faces: int = 301, frames: int = 9, seed: int = 5) -> list[torch.Tensor]:
    """The temporal module's sizes (2 heads of 16, 64 hidden units), in float32."""
    g = torch.Generator().manual_seed(seed)
    shapes_scales = [((frames, faces, 2, 16), 0.5), ((faces, 64), 0.7), ((frames - 1, 64), 0.7), ((faces, 64), 0.7),
                     ((frames - 1, 64), 0.7), ((frames - 1, faces, 32), 1.0), ((64, 32), 0.2), ((4, 64), 0.3),
                     ((32, 64), 0.2), ((64, 64), 0.15), ((64,), 0.1), ((4, 64), 0.2), ((4,), 0.1)]
    return [(scale * torch.randn(*shape, generator=g)).requires_grad_(True) for shape, scale in shapes_scales]


def test_native_float32_matches_torch_at_the_module_sizes() -> None:
    """The C loop's float32 states and every gradient equal the torch loop's to float rounding
    (the C exp is a polynomial of about 2 ulp), at the module's sizes (its vector products, 18
    blocks of 16 faces and 13 more)."""
    require_kernel("euler_loop", "float32")
    inputs = _float32_inputs()
    weights = torch.randn(9, 301, 4, generator=torch.Generator().manual_seed(1))
    results = {}
    for name in ("torch", "native"):
        states = run(*inputs, window=4, dtau=1 / 8, backend=name)
        results[name] = (states, torch.autograd.grad((states * weights).sum(), inputs))
    (ref, ref_grads), (fast, fast_grads) = results["torch"], results["native"]
    assert ref[1:].abs().mean() > 1e-2
    torch.testing.assert_close(fast, ref, rtol=1e-5, atol=1e-6)
    for index, (a, b) in enumerate(zip(fast_grads, ref_grads)):
        assert b.abs().max() > 1e-3, index
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5 * float(b.abs().max()), msg=f"input {index}")


def test_nan_reaches_the_states(backend: str) -> None:
    """A NaN input reaches the states of its face from its frame on (the trainer's NaN guard
    depends on it), and no other face."""
    inputs = [t.detach().float() for t in _inputs(5)]
    inputs[NAMES.index("context")][1, 0, 0] = float("nan")  # C^P of frame 2, face 0
    states = run(*inputs, window=3, dtau=0.25, backend=backend)
    assert torch.isnan(states[2:, 0]).all() and torch.isfinite(states[:2]).all()
    assert torch.isfinite(states[:, 1:]).all()


def test_unknown_backend_is_refused() -> None:
    with pytest.raises(ValueError, match="backend"):
        run(*_inputs(4), window=3, dtau=0.3, backend="fast")


def test_native_loop_gradients_do_not_depend_on_what_the_buffers_held(monkeypatch: pytest.MonkeyPatch) -> None:
    """The reversed loop writes every token's gradient before adding to it: with every fresh buffer
    full of NaN (``empty_like`` patched), the gradients equal those of a clean run."""
    require_kernel("euler_loop", "float64")
    inputs = _inputs(7)
    clean = torch.autograd.grad(run(*inputs, window=4, dtau=0.25, backend="native").sum(), inputs)
    empty_like = torch.empty_like

    def nan_like(t: torch.Tensor, *args: object, **kwargs: object) -> torch.Tensor:
        out = empty_like(t, *args, **kwargs)  # type: ignore[arg-type]
        return out.fill_(float("nan")) if out.is_floating_point() else out

    monkeypatch.setattr(torch, "empty_like", nan_like)
    again = torch.autograd.grad(run(*inputs, window=4, dtau=0.25, backend="native").sum(), inputs)
    for a, b in zip(clean, again):
        torch.testing.assert_close(a, b, rtol=0, atol=0)


def test_the_parts_sum_to_their_frames() -> None:
    """:meth:`TokenParts.frames` and :meth:`FirstLayer.frames` (what the torch loop is given) are the
    sums the C loop forms."""
    _, kv_face, kv_frame, per_face, per_frame, context, weight, *_ = [t.detach() for t in _inputs(5, faces=4)]
    tokens = TokenParts(kv_face, kv_frame).frames()
    first = FirstLayer(per_face, per_frame, context, weight).frames()
    assert tokens.shape == (4, 4, 8) and first.shape == (4, 4, 5)
    for t in range(4):
        torch.testing.assert_close(tokens[t], kv_face + kv_frame[t], rtol=0, atol=0)
        torch.testing.assert_close(first[t], per_face + per_frame[t] + context[t] @ weight.t(), rtol=1e-14, atol=1e-14)


def test_the_c_loop_refuses_inputs_it_would_misread() -> None:
    """The C loop reads raw rows: a weight of another shape or dtype is a one-line error, not a bad read."""
    require_kernel("euler_loop", "float64")
    inputs = [t.detach() for t in _inputs(5)]
    w2, fold, per_face, context = (NAMES.index(n) for n in ("w2", "fold", "per_face", "context"))
    for index, bad in ((w2, inputs[w2][:, :-1]), (fold, inputs[fold].float()), (per_face, inputs[per_face][:, :-1]),
                       (context, inputs[context][:, :, :-1])):
        given = list(inputs)
        given[index] = bad
        with pytest.raises(ValueError, match="euler_integrate: .* must be"):
            run(*given, window=3, dtau=0.25, backend="native")
