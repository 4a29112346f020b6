"""The Poisson (Jacobian → vertices) solver ``g(J, K_c, T_c)`` of FlexiClip.

``V* = argmin_V ‖L V − Gᵀ A J‖² + λ ‖K_c V − T_c‖²``, i.e.

    (LᵀL + λ K_cᵀK_c) V = Lᵀ Gᵀ A J + λ K_cᵀ T_c,

with ``G`` the per-face gradient (2F×V), ``A`` the face-area mass (2F×2F),
``L = GᵀAG`` the cotangent Laplacian and ``K_c`` the indicator rows of the mesh's
handles. The matrix never changes: it is factored once in float64 and every call
solves all frames and both coordinates as the columns of one batched solve. The
solve is a custom autograd function whose backward is one more solve with the same
factor (the matrix is symmetric), giving gradients to the Jacobians and targets.

Since ``G V0 = I`` on every face, ``Gᵀ A I = L V0`` and ``g(I, K_c, K_c V0) = V0``
exactly: the rest Jacobians ``J0`` are the identity in closed form.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
import torch
from torch.autograd.function import FunctionCtx, once_differentiable

from flexiclip.deform.handles import HandleDeformer
from flexiclip.deform.sparse_cholesky import SparseCholesky, SparseOperator
from flexiclip.mesh.cotangent_laplacian import cotangent_laplacian
from flexiclip.mesh.face_areas import face_areas
from flexiclip.mesh.gradient_operator import gradient_operator
from flexiclip.mesh.jacobians import jacobians as face_jacobians
from flexiclip.mesh.jacobians import rest_edge_inverse
from flexiclip.mesh.mesh import Mesh
from flexiclip.native.poisson_layout import poisson_layout_kernel

#: Default λ. ``L`` is dimensionless (cotangent weights), so λ compares a squared
#: pixel residual at a handle with the squared Laplacian residual; the handle error
#: of a move ``d`` with ``J = J0`` is about ``d · k / λ`` where ``k`` (the discrete
#: biharmonic point stiffness) is O(1) on coarse meshes and shrinks on finer ones.
#: 1e4 puts keypoints moved 20 px within ~0.01 px on a 256 px, ~300-vertex mesh
#: while the float64 factor keeps the rest shape to ~1e-9 px.
DEFAULT_CONSTRAINT_WEIGHT = 1.0e4


@dataclass
class PoissonSolverConfig:
    """Settings of :class:`PoissonSolver`.

    Attributes
    ----------
    constraint_weight : float
        λ of the handle term (not the flow-loss weight 15 of the paper).
    backend : str
        Sparse Cholesky backend: ``"auto"``, ``"native"``, ``"cholespy"`` or ``"scipy"``.
    """

    constraint_weight: float = DEFAULT_CONSTRAINT_WEIGHT
    backend: str = "auto"


class _PoissonSolve(torch.autograd.Function):
    """``V = S⁻¹ (Lᵀ Gᵀ A J + λ K_cᵀ T)`` for all frames; backward: one solve.

    Takes ``J`` ``(N, F, 2, 2)`` and handle targets ``(N, C, 2)`` in any float
    dtype, works in float64 with the frames × coordinates as columns, and returns
    ``(N, V, 2)`` in the promoted input dtype. The layout changes (a C loop for the
    Jacobians, :mod:`flexiclip.native.poisson_layout`, else one strided copy each way) live
    here so autograd sees a single node.
    """

    @staticmethod
    def forward(
        ctx: FunctionCtx, jac: torch.Tensor, handles: torch.Tensor, solver: PoissonSolver
    ) -> torch.Tensor:
        n, nf, nc, nv = jac.shape[0], jac.shape[1], handles.shape[1], solver.num_vertices
        f64, at = torch.float64, jac.device
        # (G X)[2f + a, k] = J[f, k, a]; column 2 n + k is coordinate k of frame n
        layout = poisson_layout_kernel(jac.dtype, jac.device)
        if layout is not None:  # one C loop: torch's copy of these 2-wide strides is ~4x slower
            jac_cols = layout.to_columns(jac)
        else:
            jac_cols = torch.empty((nf, 2, n, 2), dtype=f64, device=at).copy_(jac.permute(1, 3, 0, 2)).view(
                2 * nf, 2 * n)
        tgt_cols = torch.empty((nc, n, 2), dtype=f64, device=at).copy_(handles.permute(1, 0, 2)).view(nc, 2 * n)
        rhs = solver._laplacian @ (solver._grad_t_mass @ jac_cols)  # Lᵀ Gᵀ A J, L = Lᵀ
        rhs.index_add_(0, solver._handle_index(jac.device), tgt_cols, alpha=solver.constraint_weight)
        sol = solver.factor.solve(rhs)  # (V, 2N)
        ctx.solver = solver  # type: ignore[attr-defined]
        ctx.dtypes = (jac.dtype, handles.dtype)  # type: ignore[attr-defined]
        out_dtype = torch.promote_types(jac.dtype, handles.dtype)
        out = torch.empty((n, nv, 2), dtype=out_dtype, device=jac.device)
        return out.copy_(sol.view(nv, n, 2).permute(1, 0, 2))

    @staticmethod
    @once_differentiable
    def backward(
        ctx: FunctionCtx, grad: torch.Tensor
    ) -> tuple[torch.Tensor | None, torch.Tensor | None, None]:
        solver: PoissonSolver = ctx.solver  # type: ignore[attr-defined]
        jac_dtype, tgt_dtype = ctx.dtypes  # type: ignore[attr-defined]
        n, nv, nf, nc = grad.shape[0], solver.num_vertices, solver.num_faces, solver.num_handles
        grad_cols = torch.empty((nv, n, 2), dtype=torch.float64, device=grad.device)
        grad_cols = grad_cols.copy_(grad.permute(1, 0, 2)).view(nv, 2 * n)
        adj = solver.factor.solve(grad_cols)  # S symmetric: S⁻ᵀ = S⁻¹
        grad_jac = grad_tgt = None
        needs = ctx.needs_input_grad  # type: ignore[attr-defined]  # autograd sets it; FunctionCtx's stub lacks it
        if needs[0]:
            cols = solver._grad_t_mass.T @ (solver._laplacian @ adj)  # A G L adj, (2F, 2N)
            layout = poisson_layout_kernel(jac_dtype, grad.device)
            if layout is not None:
                grad_jac = layout.to_jacobians(cols, jac_dtype)
            else:
                grad_jac = torch.empty((n, nf, 2, 2), dtype=jac_dtype, device=grad.device)
                grad_jac.copy_(cols.view(nf, 2, n, 2).permute(2, 0, 3, 1))
        if needs[1]:
            rows = adj[solver._handle_index(grad.device)] * solver.constraint_weight  # (C, 2N)
            grad_tgt = torch.empty((n, nc, 2), dtype=tgt_dtype, device=grad.device)
            grad_tgt.copy_(rows.view(nc, n, 2).permute(1, 0, 2))
        return grad_jac, grad_tgt, None


class PoissonSolver(HandleDeformer):
    """Prefactored ``g(J, K_c, T_c)`` for one rest mesh.

    Parameters
    ----------
    mesh : Mesh
        Rest mesh with its handles (``handle_vertex``, ``handle_keypoint``,
        ``handle_offset``); every connected component needs at least one handle.
    constraint_weight : float
        λ of the soft handle constraints (default
        :data:`DEFAULT_CONSTRAINT_WEIGHT`).
    backend : str
        ``"auto"``, ``"native"``, ``"cholespy"`` or ``"scipy"`` (see :mod:`.sparse_cholesky`).

    Raises
    ------
    MeshError
        If a component has no handle (singular system) or a face is degenerate.
    """

    def __init__(self, mesh: Mesh, constraint_weight: float = DEFAULT_CONSTRAINT_WEIGHT,
                 backend: str = "auto") -> None:
        self._bind_handles(mesh, constraint_weight)
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
        faces = np.asarray(mesh.faces, dtype=np.int64)
        self._faces = faces
        grad = gradient_operator(vertices, faces)
        mass = sp.diags(np.repeat(face_areas(vertices, faces), 2))
        lap = cotangent_laplacian(vertices, faces)
        self._grad_t_mass = SparseOperator(grad.T @ mass)  # Gᵀ A, (V, 2F)
        self._laplacian = SparseOperator(lap)  # (V, V), symmetric
        counts = np.bincount(self._handle_vertex, minlength=mesh.num_vertices).astype(np.float64)
        system = (lap.T @ lap + self.constraint_weight * sp.diags(counts)).tocsr()
        self.factor = SparseCholesky(system, backend=backend)
        self._handle_indices: dict[str, torch.Tensor] = {}
        self._rest_inverse: dict[tuple[str, torch.dtype], tuple[torch.Tensor, torch.Tensor]] = {}

    @property
    def num_vertices(self) -> int:
        """V, the number of mesh vertices."""
        return self.mesh.num_vertices

    @property
    def num_faces(self) -> int:
        """F, the number of faces."""
        return self.mesh.num_faces

    @property
    def backend(self) -> str:
        """The sparse Cholesky backend in use."""
        return self.factor.backend

    def _handle_index(self, device: torch.device) -> torch.Tensor:
        key = str(device)
        if key not in self._handle_indices:
            self._handle_indices[key] = torch.from_numpy(self._handle_vertex).to(device)
        return self._handle_indices[key]

    def rest_jacobians(
        self, dtype: torch.dtype = torch.float32, device: torch.device | str | None = None
    ) -> torch.Tensor:
        """``J0 = I`` on every face, ``(F, 2, 2)`` (closed form, see module docs)."""
        eye = torch.eye(2, dtype=dtype, device=device)
        return eye.expand(self.num_faces, 2, 2).contiguous()

    def rest_vertices(
        self, dtype: torch.dtype = torch.float32, device: torch.device | str | None = None
    ) -> torch.Tensor:
        """Rest positions ``V0``, ``(V, 2)``."""
        return torch.as_tensor(self.mesh.vertices, dtype=dtype, device=device)

    def rest_keypoints(
        self, dtype: torch.dtype = torch.float32, device: torch.device | str | None = None
    ) -> torch.Tensor:
        """Keypoint rest positions ``V0[keypoint_ids]``, ``(M, 2)``."""
        ids = np.asarray(self.mesh.keypoint_ids, dtype=np.int64)
        return torch.as_tensor(self.mesh.vertices[ids], dtype=dtype, device=device)

    def jacobians(self, vertices: torch.Tensor) -> torch.Tensor:
        """Face Jacobians ``∇V`` of deformed vertices ``(..., V, 2)`` → ``(..., F, 2, 2)``.

        Differentiable; the rest edge inverses are cached per device and dtype.
        """
        key = (str(vertices.device), vertices.dtype)
        if key not in self._rest_inverse:
            rest = torch.as_tensor(self.mesh.vertices, dtype=torch.float64, device=vertices.device)
            faces = torch.from_numpy(self._faces).to(vertices.device)
            self._rest_inverse[key] = (faces, rest_edge_inverse(rest, faces).to(vertices.dtype))
        faces, inverse = self._rest_inverse[key]
        return face_jacobians(vertices, inverse, faces)

    def handle_targets(self, targets: torch.Tensor) -> torch.Tensor:
        """Keypoint positions ``(..., M, 2)`` → handle targets ``(..., C, 2)`` (differentiable)."""
        if targets.shape[-2:] != (self.num_keypoints, 2):
            raise ValueError(
                f"targets must be (..., {self.num_keypoints}, 2), got {tuple(targets.shape)}"
            )
        return self._targets_of(targets)

    def solve(self, jacobians: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
        """Vertices from face Jacobians and keypoint targets.

        Parameters
        ----------
        jacobians : torch.Tensor
            ``(N, F, 2, 2)`` (or ``(F, 2, 2)``, broadcast over frames).
        targets : torch.Tensor
            ``(N, M, 2)`` keypoint positions in canvas pixels.

        Returns
        -------
        torch.Tensor
            ``(N, V, 2)`` in the common dtype of the inputs, on their device;
            differentiable in both arguments.
        """
        return self.solve_handles(jacobians, self.handle_targets(targets))

    __call__ = solve

    def solve_handles(self, jacobians: torch.Tensor, handle_targets: torch.Tensor) -> torch.Tensor:
        """Like :meth:`solve` but with per-handle targets ``(N, C, 2)``.

        Parameters
        ----------
        jacobians : torch.Tensor
            ``(N, F, 2, 2)`` or ``(F, 2, 2)``.
        handle_targets : torch.Tensor
            ``(N, C, 2)`` or ``(C, 2)`` targets of ``mesh.handle_vertex``.

        Returns
        -------
        torch.Tensor
            ``(N, V, 2)`` (``(V, 2)`` if neither input has a frame axis).
        """
        nf, nc = self.num_faces, self.num_handles
        if jacobians.shape[-3:] != (nf, 2, 2) or jacobians.dim() > 4:
            raise ValueError(f"jacobians must be (N, {nf}, 2, 2), got {tuple(jacobians.shape)}")
        if handle_targets.shape[-2:] != (nc, 2) or handle_targets.dim() > 3:
            raise ValueError(f"handle targets must be (N, {nc}, 2), got {tuple(handle_targets.shape)}")
        if jacobians.device != handle_targets.device:
            raise ValueError("jacobians and targets must be on the same device")
        unbatched = jacobians.dim() == 3 and handle_targets.dim() == 2
        # frame counts broadcast by hand: torch.broadcast_shapes imports sympy (~0.3 s) on first use
        frames = {int(s[0]) for s in (jacobians.shape[:-3], handle_targets.shape[:-2]) if len(s) and s[0] != 1}
        if len(frames) > 1:
            raise ValueError(f"jacobians and targets have different frame counts {sorted(frames)}")
        n = frames.pop() if frames else 1
        jac = jacobians.expand(n, nf, 2, 2)
        tgt = handle_targets.expand(n, nc, 2)
        apply: Callable[..., Any] = _PoissonSolve.apply
        verts: torch.Tensor = apply(jac, tgt, self)
        return verts[0] if unbatched else verts
