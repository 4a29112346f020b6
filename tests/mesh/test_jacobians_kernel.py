"""The C kernel of :func:`flexiclip.mesh.jacobians.jacobians` against its torch code."""

from __future__ import annotations

import pytest
import torch

from flexiclip.mesh.jacobians import jacobians, rest_edge_inverse
from tests._support.native import require_kernel


def _mesh(seed: int = 0, nx: int = 6, ny: int = 5, dtype: torch.dtype = torch.float64):
    """A jittered grid mesh and ``(3, 2)`` batches of random deformations of it."""
    gen = torch.Generator().manual_seed(seed)
    ys, xs = torch.meshgrid(torch.arange(ny, dtype=dtype), torch.arange(nx, dtype=dtype), indexing="ij")
    rest = torch.stack([xs, ys], -1).reshape(-1, 2) + 0.2 * torch.rand(ny * nx, 2, generator=gen, dtype=dtype)
    quads = [(y * nx + x, y * nx + x + 1, (y + 1) * nx + x, (y + 1) * nx + x + 1)
             for y in range(ny - 1) for x in range(nx - 1)]
    faces = torch.tensor([f for a, b, c, d in quads for f in ((a, b, d), (a, d, c))], dtype=torch.long)
    faces = faces[torch.randperm(faces.shape[0], generator=gen)]  # faces in no particular order
    deformed = rest + 0.4 * torch.randn(3, 2, *rest.shape, generator=gen, dtype=dtype)
    return rest, faces, deformed


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_values_and_gradients_equal_the_torch_code(dtype: torch.dtype) -> None:
    require_kernel("face_jacobians", "float64" if dtype == torch.float64 else "float32")
    rest, faces, deformed = _mesh(dtype=dtype)
    inv = rest_edge_inverse(rest, faces)
    weights = torch.randn(3, 2, faces.shape[0], 2, 2, generator=torch.Generator().manual_seed(1), dtype=dtype)
    out, grads = {}, {}
    for backend in ("native", "torch"):
        x = deformed.clone().requires_grad_(True)
        out[backend] = jacobians(x, inv, faces, backend=backend)
        (grads[backend],) = torch.autograd.grad((out[backend] * weights).sum(), x)
    tol = 1e-12 if dtype == torch.float64 else 1e-5
    assert out["native"].shape == (3, 2, faces.shape[0], 2, 2)
    torch.testing.assert_close(out["native"], out["torch"], rtol=tol, atol=tol)
    torch.testing.assert_close(grads["native"], grads["torch"], rtol=tol, atol=tol)


def test_gradcheck_float64() -> None:
    require_kernel("face_jacobians", "float64")
    rest, faces, deformed = _mesh(seed=2, nx=4, ny=3)
    inv = rest_edge_inverse(rest, faces)
    x = deformed[0].clone().requires_grad_(True)
    assert torch.autograd.gradcheck(lambda v: jacobians(v, inv, faces, backend="native"), (x,))


def test_an_affine_map_gives_its_matrix_on_every_face_of_one_mesh() -> None:
    require_kernel("face_jacobians", "float64")
    rest, faces, _ = _mesh(seed=3)
    a = torch.tensor([[1.3, -0.4], [0.25, 0.8]], dtype=torch.float64)
    jac = jacobians(rest @ a.T + torch.tensor([2.0, -1.0], dtype=torch.float64), rest_edge_inverse(rest, faces),
                    faces, backend="native")
    torch.testing.assert_close(jac, a.expand(faces.shape[0], 2, 2), rtol=1e-12, atol=1e-12)


def test_a_rest_inverse_with_a_gradient_and_bad_faces_take_the_torch_code() -> None:
    rest, faces, deformed = _mesh(seed=4)
    inv = rest_edge_inverse(rest, faces).requires_grad_(True)
    jac = jacobians(deformed, inv, faces)  # auto: the torch code, which differentiates E⁻¹ too
    (d_inv,) = torch.autograd.grad(jac.sum(), inv)
    assert d_inv.abs().sum() > 0
    bad = faces.clone()
    bad[0, 0] = rest.shape[0]  # out of range: torch's index_select raises, the kernel never reads it
    with pytest.raises(IndexError):
        jacobians(deformed, inv.detach(), bad)
    with pytest.raises(ValueError, match="backend"):
        jacobians(deformed, inv.detach(), faces, backend="cuda")
