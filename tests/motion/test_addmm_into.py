"""addmm_into: ``base + x · Wᵀ`` in place, one autograd node, a narrow x's backward transposed."""

import pytest
import torch

from flexiclip.motion.addmm_into import addmm_into


def _inputs(seed: int = 0, batch: tuple[int, ...] = (5, 7), n: int = 6, k: int = 4):
    gen = torch.Generator().manual_seed(seed)
    base = torch.randn(*batch, n, generator=gen, dtype=torch.float64)
    x = torch.randn(*batch, k, generator=gen, dtype=torch.float64)
    weight = torch.randn(n, k, generator=gen, dtype=torch.float64)
    return base, x, weight


@pytest.mark.parametrize("k", [4, 32])  # narrow (transposed backward) and wide
def test_values_and_gradients_are_addmm_s(k: int) -> None:
    base, x, weight = _inputs(k=k)
    leaves = [t.clone().requires_grad_(True) for t in (base, x, weight)]
    ref_leaves = [t.clone().requires_grad_(True) for t in (base, x, weight)]
    out = addmm_into(leaves[0] * 1.0, leaves[1], leaves[2])  # a fresh base (a product), as the caller passes
    ref = ref_leaves[0] + ref_leaves[1] @ ref_leaves[2].t()
    torch.testing.assert_close(out, ref, rtol=1e-14, atol=1e-14)
    weights = torch.randn(out.shape, generator=torch.Generator().manual_seed(3), dtype=torch.float64)
    grads = torch.autograd.grad((out * weights).sum(), leaves)
    ref_grads = torch.autograd.grad((ref * weights).sum(), ref_leaves)
    for name, a, b in zip(("base", "x", "weight"), grads, ref_grads):
        assert a.shape == b.shape, name
        torch.testing.assert_close(a, b, rtol=1e-12, atol=1e-12, msg=name)


def test_gradcheck_float64() -> None:
    base, x, weight = _inputs(seed=1, batch=(3, 4), n=5, k=3)
    x.requires_grad_(True)
    weight.requires_grad_(True)
    base.requires_grad_(True)
    assert torch.autograd.gradcheck(lambda b, xx, w: addmm_into(b * 1.0, xx, w), (base, x, weight))
    wide = _inputs(seed=6, batch=(3, 2), n=4, k=10)  # past NARROW: the standard products
    for t in wide:
        t.requires_grad_(True)
    assert torch.autograd.gradcheck(lambda b, xx, w: addmm_into(b * 1.0, xx, w), wide)


def test_writes_into_base_and_returns_it() -> None:
    base, x, weight = _inputs(seed=2, batch=(9,))
    expected = base + x @ weight.t()
    out = addmm_into(base, x, weight)
    assert out is base
    torch.testing.assert_close(base, expected, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("shapes", [((5, 6), (4, 4), (6, 4)), ((5, 6), (5, 3), (6, 4)), ((5, 7), (5, 4), (6, 4))])
def test_mismatched_shapes_raise(shapes) -> None:
    base, x, weight = (torch.zeros(s, dtype=torch.float64) for s in shapes)
    with pytest.raises(ValueError, match="addmm_into"):
        addmm_into(base, x, weight)


def test_a_strided_base_raises() -> None:
    base, x, weight = _inputs(seed=4, batch=(6,))
    with pytest.raises(ValueError, match="contiguous"):
        addmm_into(base.t().contiguous().t(), x, weight)
