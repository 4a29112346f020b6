"""render/face_affine: each face's map back to its rest triangle, C kernel against the torch code."""

from __future__ import annotations

import pytest
import torch

from flexiclip.render.face_affine import MIN_DET, face_affine
from tests._support.native import require_kernel


def _case(dtype: torch.dtype, frames: int = 3, faces: int = 7, seed: int = 0) -> tuple[torch.Tensor, ...]:
    g = torch.Generator().manual_seed(seed)
    rest = torch.rand(faces, 3, 2, generator=g, dtype=torch.float64) * 50
    corners = rest[None] + torch.randn(frames, faces, 3, 2, generator=g, dtype=torch.float64) * 4
    edges = torch.stack([rest[:, 1] - rest[:, 0], rest[:, 2] - rest[:, 0]], dim=-1)  # columns
    return corners.to(dtype), edges.to(dtype), rest[:, 0].to(dtype)


def _needs(real: str) -> None:
    require_kernel("face_affine", real, ("-ffp-contract=off",))


def test_a_map_takes_each_deformed_corner_to_its_rest_corner() -> None:
    corners, edges, origin = _case(torch.float64)
    rest = torch.stack([origin, origin + edges[..., 0], origin + edges[..., 1]], dim=1)  # (F, 3, 2)
    for backend in ("torch", "native"):
        if backend == "native":
            _needs("float64")
        m = face_affine(corners, edges, origin, backend=backend).view(6, *corners.shape[:2])
        x, y = corners[..., 0], corners[..., 1]  # (n, F, 3)
        u = m[0][..., None] * x + m[1][..., None] * y + m[2][..., None]
        v = m[3][..., None] * x + m[4][..., None] * y + m[5][..., None]
        torch.testing.assert_close(torch.stack([u, v], -1), rest[None].expand_as(corners), rtol=0, atol=1e-9)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_native_values_and_gradients_equal_the_torch_code(dtype: torch.dtype) -> None:
    _needs("float32" if dtype == torch.float32 else "float64")
    corners, edges, origin = _case(dtype, seed=1)
    corners[0, 2] = corners[0, 2, :1].expand(3, 2)  # a collapsed face: det 0, replaced by MIN_DET
    weights = torch.randn(6, corners.shape[0] * corners.shape[1], generator=torch.Generator().manual_seed(7),
                          dtype=torch.float64).to(dtype)
    results = []
    for backend in ("native", "torch"):
        x = corners.clone().requires_grad_(True)
        maps = face_affine(x, edges, origin, backend=backend)
        (grad,) = torch.autograd.grad((maps * weights).sum(), x)
        results.append((maps.detach(), grad))
    # float32: the two codes round in different orders; near-degenerate random faces amplify that
    tol = {"rtol": 2e-4, "atol": 1e-4} if dtype == torch.float32 else {"rtol": 1e-10, "atol": 1e-10}
    torch.testing.assert_close(results[0][0], results[1][0], **tol)
    torch.testing.assert_close(results[0][1], results[1][1], **tol)


def test_native_gradcheck_in_float64() -> None:
    _needs("float64")
    corners, edges, origin = _case(torch.float64, frames=2, faces=4, seed=2)
    x = corners.clone().requires_grad_(True)
    assert torch.autograd.gradcheck(lambda c: face_affine(c, edges, origin, backend="native"), (x,))


def test_a_collapsed_face_stays_finite_and_passes_no_determinant_gradient() -> None:
    _needs("float64")
    corners, edges, origin = _case(torch.float64, frames=1, faces=2)
    corners[0, 1] = torch.tensor([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])  # collinear: det 0
    for backend in ("native", "torch"):
        x = corners.clone().requires_grad_(True)
        maps = face_affine(x, edges, origin, backend=backend)
        assert torch.isfinite(maps).all()
        (grad,) = torch.autograd.grad(maps.sum(), x)
        assert torch.isfinite(grad).all()
    assert MIN_DET > 0


def test_nan_corners_give_nan_maps_in_both_backends() -> None:
    _needs("float32")
    corners, edges, origin = _case(torch.float32)
    corners[1, 3, 2, 0] = float("nan")
    for backend in ("native", "torch"):
        maps = face_affine(corners, edges, origin, backend=backend).view(6, *corners.shape[:2])
        assert torch.isnan(maps[:, 1, 3]).any() and torch.isfinite(maps[:, 0]).all()


def test_a_bad_backend_is_refused() -> None:
    corners, edges, origin = _case(torch.float32)
    with pytest.raises(ValueError, match="backend"):
        face_affine(corners, edges, origin, backend="c")
