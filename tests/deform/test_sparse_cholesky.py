"""sparse_cholesky: the backends and ``"auto"``'s pick, the errors and their messages, float64 throughout, vector
and matrix right-hand sides, and SparseOperator's shape, products and transpose."""

from __future__ import annotations

import sys

import numpy as np
import pytest
import scipy.sparse as sp
import torch

import flexiclip.deform.sparse_cholesky as sc
from flexiclip.deform.sparse_cholesky import SparseCholesky, SparseOperator, symmetric_solve
from flexiclip.errors import MeshError

BACKENDS = (["native"] if sc.lu_solve_kernel() is not None else []) + (
    ["cholespy", "scipy"] if sc._cholespy_available() else ["scipy"])


def _spd(n: int = 6) -> sp.csr_matrix:
    """A path graph's Laplacian plus the identity: symmetric positive definite, integer entries."""
    lap = sp.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1], dtype=np.int64)
    return sp.csr_matrix(lap + sp.identity(n, dtype=np.int64))


def test_cholespy_is_available_exactly_when_it_imports(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "cholespy", None)  # ``import cholespy`` now raises ImportError
    assert sc._cholespy_available() is False
    monkeypatch.undo()
    try:
        import cholespy  # noqa: F401
    except ImportError:
        pytest.skip("cholespy is not installed")
    assert sc._cholespy_available() is True


@pytest.mark.parametrize("kernel", [True, False])
@pytest.mark.parametrize("available", [True, False])
def test_auto_is_the_default_and_takes_native_else_cholespy_when_it_imports_else_scipy(
        available: bool, kernel: bool, monkeypatch) -> None:
    if available and "cholespy" not in BACKENDS:
        pytest.skip("cholespy is not installed")
    if kernel and "native" not in BACKENDS:
        pytest.skip("no C compiler")
    monkeypatch.setattr(sc, "_cholespy_available", lambda: available)
    if not kernel:
        monkeypatch.setattr(sc, "lu_solve_kernel", lambda: None)
    want = "native" if kernel else "cholespy" if available else "scipy"
    assert SparseCholesky(_spd()).backend == want
    assert SparseCholesky(_spd(), backend="auto").backend == want
    for backend in BACKENDS:
        if backend != "native" or kernel:
            assert SparseCholesky(_spd(), backend=backend).backend == backend
    if not kernel:
        with pytest.raises(RuntimeError, match="LU-solve kernel cannot run here"):
            SparseCholesky(_spd(), backend="native")


@pytest.mark.parametrize("backend", BACKENDS)
def test_solves_integer_matrices_in_float64_for_vectors_and_columns(backend: str) -> None:
    matrix = _spd()
    dense = matrix.toarray().astype(np.float64)
    factor = SparseCholesky(matrix, backend=backend)
    assert factor.size == 6
    rhs = torch.linspace(-1.0, 1.0, 6, dtype=torch.float64) ** 3 + 0.1
    x = factor.solve(rhs)
    assert x.shape == (6,) and x.dtype == torch.float64
    np.testing.assert_allclose(x.numpy(), np.linalg.solve(dense, rhs.numpy()), rtol=1e-12, atol=1e-14)
    columns = torch.stack([rhs, 2 * rhs + 1, -rhs], dim=1)
    xs = factor.solve(columns)
    assert xs.shape == (6, 3)
    np.testing.assert_allclose(xs.numpy(), np.linalg.solve(dense, columns.numpy()), rtol=1e-12, atol=1e-14)
    one = factor.solve(columns[:, :1])
    assert one.shape == (6, 1)
    np.testing.assert_allclose(one.numpy(), xs[:, :1].numpy(), rtol=1e-12, atol=1e-14)
    # the differentiable solve: its backward is one more solve with the same (symmetric) matrix
    b = columns.clone().requires_grad_(True)
    symmetric_solve(factor, b).sum().backward()
    assert b.grad is not None
    np.testing.assert_allclose(b.grad.numpy(), np.linalg.solve(dense, np.ones((6, 3))), rtol=1e-12, atol=1e-14)


def test_errors_name_what_is_wrong() -> None:
    with pytest.raises(ValueError) as err:
        SparseCholesky(_spd(), backend="lapack")
    assert str(err.value) == ("unknown sparse Cholesky backend 'lapack'; "
                              "use one of ('auto', 'native', 'cholespy', 'scipy')")
    with pytest.raises(ValueError) as err:
        SparseCholesky(sp.csr_matrix(np.ones((2, 3))), backend="scipy")
    assert str(err.value) == "matrix must be square, got shape (2, 3)"
    singular = sp.csr_matrix(np.array([[1.0, -1.0], [-1.0, 1.0]]))
    with pytest.raises(MeshError) as mesh_err:
        SparseCholesky(singular, backend="scipy")
    assert str(mesh_err.value).startswith("deformation system is singular (") and str(mesh_err.value).endswith(")")
    if "cholespy" in BACKENDS:
        with pytest.raises(MeshError) as mesh_err:
            SparseCholesky(singular, backend="cholespy")
        assert str(mesh_err.value).startswith("deformation system is not positive definite (")
    factor = SparseCholesky(_spd(), backend="scipy")
    with pytest.raises(TypeError) as type_err:
        factor.solve(torch.ones(6, dtype=torch.float32))
    assert str(type_err.value) == "SparseCholesky.solve needs float64, got torch.float32"
    with pytest.raises(ValueError) as err:
        factor.solve(torch.ones(5, 2, dtype=torch.float64))
    assert str(err.value) == "rhs has 5 rows, matrix has 6"


def test_sparse_operator_shape_products_and_transpose() -> None:
    matrix = sp.csr_matrix(np.array([[1, 0, 2, 0], [0, 3, 0, 4], [5, 0, 0, 6]], dtype=np.int64))
    op = SparseOperator(matrix)
    assert op.shape == (3, 4) and op.T.shape == (4, 3) and op.T.T is op
    dense = torch.arange(8, dtype=torch.float64).reshape(4, 2) / 3
    product = op @ dense
    assert product.dtype == torch.float64 and product.shape == (3, 2)
    np.testing.assert_allclose(product.numpy(), matrix.toarray() @ dense.numpy(), rtol=1e-15)
    np.testing.assert_allclose((op.T @ product).numpy(), matrix.toarray().T @ product.numpy(), rtol=1e-15)
    with pytest.raises(TypeError) as err:
        op @ dense.float()
    assert str(err.value) == "SparseOperator needs float64, got torch.float32"


def _mesh_like(n: int, seed: int) -> sp.csr_matrix:
    """``LᵀL + λ KᵀK``-like: a random planar graph's Laplacian squared plus a few pinned rows (SPD)."""
    rng = np.random.default_rng(seed)
    from scipy.spatial import Delaunay

    tri = Delaunay(rng.random((n, 2))).simplices
    edges = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    adj = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n)).tocsr()
    adj = ((adj + adj.T) > 0).astype(np.float64)
    lap = sp.diags(np.asarray(adj.sum(1)).ravel()) - adj
    pins = sp.diags(np.isin(np.arange(n), rng.choice(n, 5, replace=False)).astype(np.float64) * 10.0)
    return sp.csr_matrix(lap.T @ lap + pins)


@pytest.mark.parametrize("columns", [1, 7, 8, 32, 48, 45])
def test_native_matches_the_other_backends_on_mesh_systems(columns: int) -> None:
    """The C sweeps (blocks of 32 and 8 columns and single ones: every width here) solve ``S X = B``
    to the residual of SuperLU's own solve, and agree with every other backend."""
    if "native" not in BACKENDS:
        pytest.skip("no C compiler")
    matrix = _mesh_like(300, seed=columns)
    rhs = torch.from_numpy(np.random.default_rng(1).normal(size=(300, columns)) * 50)
    x = SparseCholesky(matrix, backend="native").solve(rhs)
    assert x.shape == (300, columns) and x.dtype == torch.float64
    scale = float(rhs.abs().max())
    residual = np.abs(matrix @ x.numpy() - rhs.numpy()).max() / scale
    reference = SparseCholesky(matrix, backend="scipy").solve(rhs)
    residual_ref = np.abs(matrix @ reference.numpy() - rhs.numpy()).max() / scale
    assert residual < max(10 * residual_ref, 1e-13)
    for backend in BACKENDS:
        other = SparseCholesky(matrix, backend=backend).solve(rhs)
        torch.testing.assert_close(x, other, rtol=1e-9, atol=1e-9 * float(other.abs().max()))


def test_native_refuses_a_matrix_that_is_not_positive_definite() -> None:
    """Symmetric and invertible but indefinite: a negative pivot, in one line."""
    if "native" not in BACKENDS:
        pytest.skip("no C compiler")
    indefinite = sp.csr_matrix(np.array([[1.0, 2.0], [2.0, 1.0]]))
    with pytest.raises(MeshError, match="^deformation system is not positive definite"):
        SparseCholesky(indefinite, backend="native")
    with pytest.raises(MeshError, match="^deformation system is singular"):
        SparseCholesky(sp.csr_matrix(np.array([[1.0, -1.0], [-1.0, 1.0]])), backend="native")
