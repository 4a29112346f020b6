"""PoissonSolver g(J, K, T): exactness, soft constraints, gradients, backends, dtypes."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
import torch

from flexiclip.deform.poisson_solver import PoissonSolver
from flexiclip.deform.sparse_cholesky import SparseCholesky
from flexiclip.errors import MeshError
from flexiclip.mesh.cotangent_laplacian import cotangent_laplacian
from flexiclip.mesh.face_areas import face_areas
from flexiclip.mesh.gradient_operator import gradient_operator
from flexiclip.mesh.mesh import Mesh

from tests._support.meshes import ellipse_mesh

BACKENDS = ["cholespy", "scipy"]


def _disk_mesh(
    n_boundary: int = 40, max_area: float = 150.0, num_keypoints: int = 10, seed: int = 0
) -> Mesh:
    """Ellipse of ~200 px width on a 256 px canvas with keypoints as mesh vertices."""
    return ellipse_mesh(n_boundary, 100, 80, (0.1, 0.85), num_keypoints, max_area, seed)


def _small_mesh() -> Mesh:
    return _disk_mesh(n_boundary=8, max_area=2500.0, num_keypoints=3)


def _rotation(theta: float) -> torch.Tensor:
    c, s = math.cos(theta), math.sin(theta)
    return torch.tensor([[c, -s], [s, c]], dtype=torch.float64)


def _rest(mesh: Mesh) -> tuple[torch.Tensor, torch.Tensor]:
    v0 = torch.tensor(mesh.vertices)
    return v0, v0[torch.tensor(mesh.keypoint_ids)]


@pytest.mark.parametrize("backend", BACKENDS)
def test_rest_jacobians_reproduce_rest_mesh(backend: str) -> None:
    mesh = _disk_mesh()
    solver = PoissonSolver(mesh, backend=backend)
    assert solver.backend == backend
    v0, kp = _rest(mesh)
    j0 = solver.rest_jacobians(torch.float64)
    assert j0.shape == (solver.num_faces, 2, 2) and torch.equal(j0[3], torch.eye(2, dtype=torch.float64))
    out = solver.solve(j0[None].expand(3, -1, -1, -1), kp[None].expand(3, -1, -1))
    assert out.shape == (3, solver.num_vertices, 2)
    assert (out - v0).abs().max() < 1e-6
    assert torch.allclose(solver.jacobians(out), j0, atol=1e-6)


def test_rigid_motion_is_reproduced() -> None:
    mesh = _disk_mesh()
    solver = PoissonSolver(mesh)
    v0, kp = _rest(mesh)
    thetas = [0.3, -1.1, 2.5]
    shifts = torch.tensor([[10.0, -4.0], [-30.0, 7.0], [0.0, 55.0]], dtype=torch.float64)
    rots = torch.stack([_rotation(t) for t in thetas])  # (3, 2, 2)
    targets = kp @ rots.transpose(1, 2) + shifts[:, None]
    jac = rots[:, None].expand(-1, solver.num_faces, -1, -1)
    out = solver.solve(jac, targets)
    expected = v0 @ rots.transpose(1, 2) + shifts[:, None]
    assert (out - expected).abs().max() < 1e-6


def test_matches_dense_least_squares() -> None:
    """The normal equations solve the stated least-squares problem (dense lstsq)."""
    mesh = _small_mesh()
    lam = 37.0
    solver = PoissonSolver(mesh, constraint_weight=lam)
    v, f = mesh.vertices, mesh.faces
    lap = cotangent_laplacian(v, f).toarray()
    gta = (gradient_operator(v, f).T @ sp.diags(np.repeat(face_areas(v, f), 2))).toarray()
    rng = np.random.default_rng(3)
    jac = rng.normal(size=(f.shape[0], 2, 2)) + np.eye(2)
    tgt = v[mesh.keypoint_ids] + rng.normal(scale=5.0, size=(3, 2))
    k = np.zeros((3, v.shape[0]))
    k[np.arange(3), mesh.handle_vertex] = 1.0
    system = np.vstack([lap, math.sqrt(lam) * k])
    rhs = np.vstack([gta @ np.swapaxes(jac, 1, 2).reshape(-1, 2), math.sqrt(lam) * tgt])
    expected = np.linalg.lstsq(system, rhs, rcond=None)[0]
    out = solver.solve(torch.tensor(jac)[None], torch.tensor(tgt)[None])[0]
    assert np.abs(out.numpy() - expected).max() < 1e-8


def test_default_weight_keypoints_within_one_pixel_of_20px_moves() -> None:
    mesh = _disk_mesh()
    solver = PoissonSolver(mesh)
    _, kp = _rest(mesh)
    gen = torch.Generator().manual_seed(0)
    direction = torch.randn(4, solver.num_keypoints, 2, generator=gen, dtype=torch.float64)
    targets = kp + 20.0 * direction / direction.norm(dim=-1, keepdim=True)
    out = solver.solve(solver.rest_jacobians(torch.float64), targets)
    err = (out[:, torch.tensor(mesh.keypoint_ids)] - targets).norm(dim=-1)
    assert err.max() < 1.0
    # the constraint matters: a tiny weight does not pin the keypoints
    weak = PoissonSolver(mesh, constraint_weight=1e-3).solve(solver.rest_jacobians(torch.float64), targets)
    assert (weak[:, torch.tensor(mesh.keypoint_ids)] - targets).norm(dim=-1).max() > 2.0


@pytest.mark.parametrize("backend", BACKENDS)
def test_gradcheck_jacobians_and_targets(backend: str) -> None:
    mesh = _small_mesh()
    solver = PoissonSolver(mesh, constraint_weight=50.0, backend=backend)
    _, kp = _rest(mesh)
    gen = torch.Generator().manual_seed(1)
    jac = (solver.rest_jacobians(torch.float64) + 0.1 * torch.randn(2, solver.num_faces, 2, 2, generator=gen,
           dtype=torch.float64)).requires_grad_()
    tgt = (kp + torch.randn(2, 3, 2, generator=gen, dtype=torch.float64)).requires_grad_()
    assert torch.autograd.gradcheck(solver.solve, (jac, tgt))


def test_backends_agree() -> None:
    mesh = _disk_mesh()
    gen = torch.Generator().manual_seed(2)
    solvers = [PoissonSolver(mesh, backend=b) for b in BACKENDS]
    jac = torch.eye(2, dtype=torch.float64) + 0.2 * torch.randn(5, mesh.num_faces, 2, 2, generator=gen,
                                                                 dtype=torch.float64)
    tgt = torch.tensor(mesh.vertices[mesh.keypoint_ids]) + 10 * torch.randn(5, 10, 2, generator=gen,
                                                                            dtype=torch.float64)
    outs = []
    for solver in solvers:
        j, t = jac.clone().requires_grad_(), tgt.clone().requires_grad_()
        out = solver.solve(j, t)
        (out * torch.linspace(-1, 1, out.numel(), dtype=torch.float64).reshape(out.shape)).sum().backward()
        outs.append((out.detach(), j.grad, t.grad))
    for a, b in zip(*outs):
        assert torch.allclose(a, b, rtol=1e-9, atol=1e-9)


def test_float32_matches_float64() -> None:
    mesh = _disk_mesh()
    solver = PoissonSolver(mesh)
    gen = torch.Generator().manual_seed(4)
    jac = torch.eye(2, dtype=torch.float64) + 0.1 * torch.randn(2, mesh.num_faces, 2, 2, generator=gen,
                                                                 dtype=torch.float64)
    tgt = torch.tensor(mesh.vertices[mesh.keypoint_ids]) + 15 * torch.randn(2, 10, 2, generator=gen,
                                                                            dtype=torch.float64)
    ref = solver.solve(jac, tgt)
    j32, t32 = jac.float().requires_grad_(), tgt.float().requires_grad_()
    out = solver.solve(j32, t32)
    assert out.dtype == torch.float32
    assert (out.double() - ref).abs().max() < 1e-4
    out.sum().backward()
    assert j32.grad is not None and j32.grad.dtype == torch.float32
    assert t32.grad is not None and t32.grad.dtype == torch.float32


def test_broadcast_and_handle_offsets() -> None:
    """A second component bound to keypoint 0 by an offset translates with it."""
    a = _small_mesh()
    v = np.vstack([a.vertices, a.vertices + [300.0, 0.0]])
    f = np.vstack([a.faces, a.faces + a.num_vertices])
    extra = a.num_vertices + int(a.keypoint_ids[1])
    offset = v[extra] - v[a.keypoint_ids[0]]
    mesh = Mesh(
        vertices=v, faces=f, keypoint_ids=a.keypoint_ids, handle_vertex=np.r_[a.handle_vertex, extra],
        handle_keypoint=np.r_[a.handle_keypoint, 0], handle_offset=np.vstack([a.handle_offset, offset]),
        face_layer=np.r_[np.zeros(len(a.faces)), np.ones(len(a.faces))].astype(np.int64),
    )
    solver = PoissonSolver(mesh)
    assert (solver.num_vertices, solver.num_keypoints, solver.num_handles) == (len(v), 3, 4)
    shift = torch.tensor([[3.0, -2.0], [-8.0, 1.5]], dtype=torch.float64)
    kp = torch.tensor(v[mesh.keypoint_ids])
    out = solver.solve(solver.rest_jacobians(torch.float64), kp + shift[:, None])  # J broadcast
    assert (out - (torch.tensor(v) + shift[:, None])).abs().max() < 1e-6


def test_component_without_handle_raises() -> None:
    a = _small_mesh()
    v = np.vstack([a.vertices, a.vertices + [300.0, 0.0]])
    f = np.vstack([a.faces, a.faces + a.num_vertices])
    mesh = Mesh(
        vertices=v, faces=f, keypoint_ids=a.keypoint_ids, handle_vertex=a.handle_vertex,
        handle_keypoint=a.handle_keypoint, handle_offset=a.handle_offset,
        face_layer=np.zeros(len(f), np.int64),
    )
    with pytest.raises(MeshError, match="no handle"):
        PoissonSolver(mesh)


def test_sparse_cholesky_not_positive_definite_raises() -> None:
    singular = sp.csr_matrix(np.array([[1.0, -1.0], [-1.0, 1.0]]))
    for backend in BACKENDS:
        with pytest.raises(MeshError):
            SparseCholesky(singular, backend=backend)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_cuda_matches_cpu() -> None:
    mesh = _disk_mesh()
    solver = PoissonSolver(mesh)
    jac = solver.rest_jacobians(torch.float32, "cuda")[None].expand(70, -1, -1, -1)  # 140 columns
    tgt = torch.tensor(mesh.vertices[mesh.keypoint_ids], dtype=torch.float32, device="cuda") + torch.randn(
        70, 10, 2, device="cuda")
    tgt.requires_grad_()
    out = solver.solve(jac, tgt)
    out.sum().backward()
    ref = solver.solve(jac.cpu(), tgt.detach().cpu())
    assert out.device.type == "cuda" and (out.cpu() - ref).abs().max() < 1e-4


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_layout_kernel_equals_the_strided_copies(dtype: torch.dtype) -> None:
    """The C layout changes put every entry where torch's permuted copies do (a non-contiguous input too)."""
    from flexiclip.native.poisson_layout import poisson_layout_kernel
    from tests._support.native import require_kernel

    require_kernel("poisson_layout", "float64" if dtype == torch.float64 else "float32")
    layout = poisson_layout_kernel(dtype, torch.device("cpu"))
    assert layout is not None
    gen = torch.Generator().manual_seed(4)
    jac = torch.randn(7, 5, 2, 2, generator=gen, dtype=dtype).transpose(0, 1).contiguous().transpose(0, 1)
    assert not jac.is_contiguous()
    expect = torch.empty((5, 2, 7, 2), dtype=torch.float64).copy_(jac.permute(1, 3, 0, 2)).view(10, 14)
    assert torch.equal(layout.to_columns(jac), expect)
    cols = torch.randn(10, 14, generator=gen, dtype=torch.float64)
    back = torch.empty((7, 5, 2, 2), dtype=dtype).copy_(cols.view(5, 2, 7, 2).permute(2, 0, 3, 1))
    assert torch.equal(layout.to_jacobians(cols, dtype), back)


def test_solve_and_gradients_are_the_same_without_the_layout_kernel(monkeypatch: pytest.MonkeyPatch) -> None:
    import flexiclip.deform.poisson_solver as poisson

    mesh = _disk_mesh()
    solver = PoissonSolver(mesh)
    _, kp = _rest(mesh)
    gen = torch.Generator().manual_seed(5)
    jac = (solver.rest_jacobians() + 0.2 * torch.randn(3, mesh.num_faces, 2, 2, generator=gen)).requires_grad_()
    tgt = kp.float().expand(3, -1, -1).contiguous().requires_grad_()
    weight = torch.randn(3, mesh.num_vertices, 2, generator=gen)

    def run() -> tuple[torch.Tensor, ...]:
        out = solver.solve(jac, tgt)
        return (out, *torch.autograd.grad((out * weight).sum(), (jac, tgt)))

    fast = run()
    monkeypatch.setattr(poisson, "poisson_layout_kernel", lambda *args: None)
    slow = run()
    for a, b in zip(fast, slow):
        assert torch.equal(a, b)
