"""Two-step as-rigid-as-possible (ARAP) shape manipulation, the baseline deformer.

Igarashi, Moscovich & Hughes, "As-Rigid-As-Possible Shape Manipulation" (SIGGRAPH
2005), in the edge-based form of Igarashi & Igarashi, "Implementing As-Rigid-As-
Possible Shape Manipulation and Surface Flattening" (JGT 2009), as used by
AniClipart:

1. *Scale-free construction.* For every edge ``k = (i, j)`` with neighbourhood
   ``g_k = {i, j, l, r}`` (``l, r`` the opposite corners of its one or two
   triangles), the similarity ``T_k = [[c, s], [-s, c]]`` (plus translation) that
   best maps the rest neighbourhood onto the deformed one is linear in the deformed
   positions: ``(c, s) = H_k v'_{g_k}``. The energy
   ``Σ_k ‖(v'_j − v'_i) − T_k(v') e_k‖² + w ‖K v' − q‖²`` is therefore quadratic in
   ``v'`` (x and y coupled): one ``2V × 2V`` linear system.
2. *Scale adjustment.* ``T_k`` is recomputed from ``v'``, normalised to a rotation
   ``R_k = T_k / √(c² + s²)``, and the final positions minimise
   ``Σ_k ‖(v''_j − v''_i) − R_k e_k‖² + w ‖K v'' − q‖²`` (graph Laplacian, x and y
   separate, ``V × V``).

Handles are soft constraints with a large weight ``w``; both matrices are factored
once in float64. ``v = rest`` and any rigid motion have zero energy in both steps
and satisfy the constraints, so rest targets and rigid handle motions are
reproduced exactly. Parts of the mesh with a single handle vertex (whose rotation
and scale step 1 cannot see) get a tiny pull towards their rest shape translated
with that handle, which keeps the system definite and still has zero energy for
rigid motions. Everything after the factorisation is batched torch: the solves are
autograd functions whose backward is one solve with the same factor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import torch

from flexiclip.deform.handles import HandleDeformer, face_components
from flexiclip.deform.sparse_cholesky import SparseCholesky, symmetric_solve
from flexiclip.errors import MeshError
from flexiclip.mesh.face_areas import face_areas
from flexiclip.mesh.mesh import Mesh

#: Default weight of the handle constraints (edge terms are O(1) dimensionless,
#: so 1e4 makes the constraints effectively hard: handle error ≈ move × 1e-4).
DEFAULT_ARAP_CONSTRAINT_WEIGHT = 1.0e4
_SINGLE_HANDLE_WEIGHT = 1.0e-3  # pull of one-handle parts towards their translated rest shape


@dataclass
class ARAPConfig:
    """Settings of :class:`ARAPDeformer`.

    Attributes
    ----------
    constraint_weight : float
        Weight ``w`` of the soft handle constraints in both steps.
    backend : str
        Sparse Cholesky backend: ``"auto"``, ``"native"``, ``"cholespy"`` or ``"scipy"``.
    """

    constraint_weight: float = DEFAULT_ARAP_CONSTRAINT_WEIGHT
    backend: str = "auto"


def _edge_neighbourhoods(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique edges with their opposite corners.

    Returns
    -------
    neighbourhood : np.ndarray
        ``(E, 4)`` int64 ``[i, j, l, r]``; ``r = i`` where the edge has one face.
    valid : np.ndarray
        ``(E, 4)`` bool, False for the padded ``r`` of boundary edges.
    """
    a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
    start = np.concatenate([a, b, c])
    end = np.concatenate([b, c, a])
    opposite = np.concatenate([c, a, b])
    lo, hi = np.minimum(start, end), np.maximum(start, end)
    keys = lo * (int(faces.max()) + 1) + hi
    order = np.argsort(keys, kind="stable")
    keys, lo, hi, opposite = keys[order], lo[order], hi[order], opposite[order]
    first = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    counts = np.diff(np.r_[first, keys.size])
    if counts.max(initial=1) > 2:
        raise MeshError("mesh has an edge shared by more than two faces; re-mesh the silhouette")
    second = np.where(counts == 2, first + 1, first)
    nbhd = np.stack([lo[first], hi[first], opposite[first], opposite[second]], axis=1)
    valid = np.ones_like(nbhd, dtype=bool)
    valid[counts == 1, 3] = False
    nbhd[counts == 1, 3] = nbhd[counts == 1, 0]
    return nbhd.astype(np.int64), valid


def _similarity_fit(rest: np.ndarray, nbhd: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Rows of ``(GᵀG)⁻¹Gᵀ`` giving ``(c, s)`` from deformed neighbourhood coordinates.

    Returns
    -------
    np.ndarray
        ``(E, 2, 8)``; ``(c, s) = H @ [x_i, y_i, x_j, y_j, x_l, y_l, x_r, y_r]``.
    """
    local = rest[nbhd] - rest[nbhd[:, :1]]  # centred on v_i for conditioning, (E, 4, 2)
    mask = valid[:, :, None].astype(np.float64)
    x, y = local[..., 0], local[..., 1]
    one, zero = np.ones_like(x), np.zeros_like(x)
    rows_x = np.stack([x, y, one, zero], axis=-1)  # (E, 4, 4)
    rows_y = np.stack([y, -x, zero, one], axis=-1)
    design = np.stack([rows_x, rows_y], axis=2) * mask[..., None]  # (E, 4, 2, 4)
    design = design.reshape(-1, 8, 4)
    normal = np.swapaxes(design, 1, 2) @ design  # (E, 4, 4)
    return np.linalg.solve(normal, np.swapaxes(design, 1, 2))[:, :2, :]


class ARAPDeformer(torch.nn.Module, HandleDeformer):
    """Batched, differentiable two-step ARAP deformation driven by keypoints.

    Parameters
    ----------
    mesh : Mesh
        Rest mesh with handles; every connected part needs a handle.
    constraint_weight : float
        Weight of the soft handle constraints.
    backend : str
        Sparse Cholesky backend (``"auto"``, ``"native"``, ``"cholespy"``, ``"scipy"``).

    Raises
    ------
    MeshError
        If a part of the mesh has no handle or a face is degenerate.
    """

    def __init__(self, mesh: Mesh, constraint_weight: float = DEFAULT_ARAP_CONSTRAINT_WEIGHT,
                 backend: str = "auto") -> None:
        super().__init__()
        self._bind_handles(mesh, constraint_weight)
        rest = np.asarray(mesh.vertices, dtype=np.float64)
        faces = np.asarray(mesh.faces, dtype=np.int64)
        face_areas(rest, faces)  # validates non-degenerate faces
        num_v = rest.shape[0]
        hv = self._handle_vertex
        self._rest = rest
        nbhd, valid = _edge_neighbourhoods(faces)
        fit = _similarity_fit(rest, nbhd, valid)  # (E, 2, 8)
        edge = rest[nbhd[:, 1]] - rest[nbhd[:, 0]]  # (E, 2)
        self._nbhd, self._fit, self._edge = nbhd, fit, edge
        # step 1: residual_k = h_k @ v'_gk with h_k = select(v_j − v_i) − [[ex, ey], [ey, −ex]] H_k
        ex, ey = edge[:, 0], edge[:, 1]
        emat = np.stack([np.stack([ex, ey], -1), np.stack([ey, -ex], -1)], axis=1)  # (E, 2, 2)
        select = np.zeros((1, 2, 8))
        select[0, 0, 0], select[0, 1, 1], select[0, 0, 2], select[0, 1, 3] = -1, -1, 1, 1
        h = select - emat @ fit  # (E, 2, 8)
        num_e = nbhd.shape[0]
        rows = np.broadcast_to(2 * np.arange(num_e)[:, None, None] + np.arange(2)[None, :, None], h.shape)
        cols = np.broadcast_to((2 * nbhd[:, :, None] + np.arange(2)).reshape(num_e, 1, 8), h.shape)
        a1 = sp.csr_matrix((h.ravel(), (rows.ravel(), cols.ravel())), shape=(2 * num_e, 2 * num_v))
        counts = np.bincount(hv, minlength=num_v).astype(np.float64)
        reg_vertex, reg_handle = self._single_handle_parts(faces, num_v)
        reg = np.zeros(num_v)
        reg[reg_vertex] = _SINGLE_HANDLE_WEIGHT
        diag1 = np.repeat(self.constraint_weight * counts + reg, 2)
        self._factor1 = SparseCholesky((a1.T @ a1 + sp.diags(diag1)).tocsr(), backend=backend)
        self._reg_vertex, self._reg_handle = reg_vertex, reg_handle
        self._reg_offset = _SINGLE_HANDLE_WEIGHT * (rest[reg_vertex] - rest[hv[reg_handle]])
        # step 2: graph Laplacian DᵀD of the edges plus the handle diagonal
        inc_rows = np.repeat(np.arange(num_e), 2)
        inc_cols = nbhd[:, :2].ravel()
        inc_vals = np.tile([-1.0, 1.0], num_e)
        d = sp.csr_matrix((inc_vals, (inc_rows, inc_cols)), shape=(num_e, num_v))
        system2 = (d.T @ d + sp.diags(self.constraint_weight * counts)).tocsr()
        self._factor2 = SparseCholesky(system2, backend=backend)
        self._cache: dict[tuple[str, torch.dtype], dict[str, torch.Tensor]] = {}

    def _single_handle_parts(self, faces: np.ndarray, num_v: int) -> tuple[np.ndarray, np.ndarray]:
        """Vertices of parts with one distinct handle vertex, and that handle's index."""
        _, labels = face_components(faces, num_v)
        hv = self._handle_vertex
        parts, first = np.unique(labels[hv], return_index=True)
        distinct = np.unique(np.stack([labels[hv], hv], axis=1), axis=0)[:, 0]
        per_part = np.bincount(distinct, minlength=labels.max() + 1)
        handle_of_part = np.full(labels.max() + 1, -1, dtype=np.int64)
        handle_of_part[parts] = first  # index (into the handles) of one handle per part
        single = per_part[labels] == 1
        vertex = np.flatnonzero(single).astype(np.int64)
        return vertex, handle_of_part[labels[vertex]]

    def _tensors(self, device: torch.device, dtype: torch.dtype) -> dict[str, torch.Tensor]:
        key = (str(device), dtype)
        if key not in self._cache:
            def long(a: np.ndarray) -> torch.Tensor:
                return torch.from_numpy(a).to(device)

            def real(a: np.ndarray) -> torch.Tensor:
                return torch.from_numpy(np.ascontiguousarray(a)).to(device=device, dtype=dtype)

            self._cache[key] = {
                "nbhd": long(self._nbhd.ravel()),
                "edge_i": long(np.ascontiguousarray(self._nbhd[:, 0])),
                "edge_j": long(np.ascontiguousarray(self._nbhd[:, 1])),
                "fit": real(self._fit),
                "edge": real(self._edge),
                "hv": long(self._handle_vertex),
                "reg_vertex": long(self._reg_vertex),
                "reg_handle": long(self._reg_handle),
                "reg_offset": real(self._reg_offset),
            }
        return self._cache[key]

    @property
    def backend(self) -> str:
        """The sparse Cholesky backend in use."""
        return self._factor1.backend

    def forward(self, targets: torch.Tensor) -> torch.Tensor:
        """Deform the rest mesh so the keypoints follow ``targets``.

        Parameters
        ----------
        targets : torch.Tensor
            ``(N, M, 2)`` keypoint positions per frame (canvas pixels).

        Returns
        -------
        torch.Tensor
            ``(N, V, 2)`` vertices in the dtype/device of ``targets``, differentiable.
        """
        if targets.dim() != 3 or targets.shape[-2:] != (self.num_keypoints, 2):
            raise ValueError(f"targets must be (N, {self.num_keypoints}, 2), got {tuple(targets.shape)}")
        return self.forward_handles(self._targets_of(targets))

    def forward_handles(self, handle_targets: torch.Tensor) -> torch.Tensor:
        """Like :meth:`forward` with per-handle targets ``(N, C, 2)`` → ``(N, V, 2)``."""
        num_c = self._handle_vertex.shape[0]
        if handle_targets.dim() != 3 or handle_targets.shape[-2:] != (num_c, 2):
            raise ValueError(f"handle targets must be (N, {num_c}, 2), got {tuple(handle_targets.shape)}")
        out_dtype = handle_targets.dtype
        n, num_v = handle_targets.shape[0], self._rest.shape[0]
        t = self._tensors(handle_targets.device, torch.float64)
        w = self.constraint_weight
        # layout (V, 2, N): vertex-major, so the step-1 columns (2V, N) and the
        # step-2 columns (V, 2N) are views and neighbourhood gathers are contiguous
        q = handle_targets.to(torch.float64).permute(1, 2, 0)  # (C, 2, N)
        # step 1: scale-free similarity construction, x and y coupled
        rhs = q.new_zeros(num_v, 2, n).index_add(0, t["hv"], w * q)
        if t["reg_vertex"].numel():
            pull = _SINGLE_HANDLE_WEIGHT * q[t["reg_handle"]] + t["reg_offset"][:, :, None]
            rhs = rhs.index_add(0, t["reg_vertex"], pull)
        v1 = symmetric_solve(self._factor1, rhs.reshape(2 * num_v, n)).view(num_v, 2, n)
        # step 2: rotations of the step-1 similarities, then fit the rotated rest edges
        gathered = v1[t["nbhd"]].view(-1, 8, n)  # (E, 8, N)
        cs = torch.bmm(t["fit"], gathered)  # (E, 2, N)
        scale = (cs[:, 0].square() + cs[:, 1].square()).sqrt().clamp_min(1e-12)
        c, s = cs[:, 0] / scale, cs[:, 1] / scale  # (E, N) rotation cos / sin
        ex, ey = t["edge"][:, :1], t["edge"][:, 1:]
        rotated = torch.stack([c * ex + s * ey, c * ey - s * ex], dim=1)  # (E, 2, N)
        rhs2 = q.new_zeros(num_v, 2, n).index_add(0, t["hv"], w * q)
        rhs2 = rhs2.index_add(0, t["edge_j"], rotated).index_add(0, t["edge_i"], -rotated)
        v2 = symmetric_solve(self._factor2, rhs2.view(num_v, 2 * n)).view(num_v, 2, n)
        return v2.permute(2, 0, 1).to(out_dtype).contiguous()
