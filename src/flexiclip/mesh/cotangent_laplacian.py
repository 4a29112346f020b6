"""Cotangent Laplacian of a 2-D triangle mesh, assembled as ``Gᵀ A G``."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from flexiclip.mesh.face_areas import face_areas
from flexiclip.mesh.gradient_operator import gradient_operator


def cotangent_laplacian(vertices: np.ndarray, faces: np.ndarray) -> sp.csr_matrix:
    """Positive semi-definite cotangent Laplacian ``L = Gᵀ A G``.

    ``G`` is :func:`~flexiclip.mesh.gradient_operator.gradient_operator` and
    ``A = diag(areas repeated twice)`` the face-area mass matrix, so
    ``uᵀ L u = ∫ |∇u|²``. Entrywise this is the cotangent formula
    ``L_ij = -½ (cot α_ij + cot β_ij)`` for an edge ``ij`` and
    ``L_ii = -Σ_j L_ij``; constants are in its null space.

    Parameters
    ----------
    vertices, faces : np.ndarray
        ``(V, 2)`` rest positions and ``(F, 3)`` integer vertex indices.

    Returns
    -------
    scipy.sparse.csr_matrix
        ``(V, V)`` float64, symmetric positive semi-definite.
    """
    grad = gradient_operator(vertices, faces)
    mass = sp.diags(np.repeat(face_areas(vertices, faces), 2))
    lap = (grad.T @ mass @ grad).tocsr()
    lap = 0.5 * (lap + lap.T)  # exact symmetry (rounding)
    lap.sum_duplicates()
    return lap.tocsr()
