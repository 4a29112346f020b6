"""Per-face gradient of piecewise-linear (P1) functions on a 2-D triangle mesh."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from flexiclip.mesh.face_areas import face_areas


def gradient_operator(vertices: np.ndarray, faces: np.ndarray) -> sp.csr_matrix:
    """Sparse matrix ``G`` mapping vertex values to per-face constant gradients.

    For a P1 function with vertex values ``u`` (``(V,)``), ``(G @ u)[2 f]`` is
    ``∂u/∂x`` on face ``f`` and ``(G @ u)[2 f + 1]`` is ``∂u/∂y``. Applied to
    deformed positions ``X`` (``(V, 2)``), ``(G @ X)[2 f + a, k] = ∂X_k/∂x_a``,
    i.e. the transpose of the face Jacobian ``J[f]``.

    With rest edges ``E = [p1 - p0, p2 - p0]`` (as columns) the gradient (as a row)
    is ``[u1 - u0, u2 - u0] @ E⁻¹``, so each row has three entries that sum to 0.

    Parameters
    ----------
    vertices, faces : np.ndarray
        ``(V, 2)`` rest positions and ``(F, 3)`` integer vertex indices (either orientation).

    Returns
    -------
    scipy.sparse.csr_matrix
        ``(2 F, V)`` float64 gradient operator.

    Raises
    ------
    MeshError
        If a face is degenerate.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    face_areas(v, f)  # validates non-degenerate faces
    num_faces = f.shape[0]
    edges = np.stack([v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]], axis=-1)  # (F, 2, 2)
    inv = np.linalg.inv(edges)  # (F, 2, 2); rows multiply (u1 - u0), (u2 - u0)
    # coefficient of vertex (0, 1, 2) in d/dx_a: (-(inv[0,a] + inv[1,a]), inv[0,a], inv[1,a])
    coeff = np.stack([-(inv[:, 0, :] + inv[:, 1, :]), inv[:, 0, :], inv[:, 1, :]], axis=1)  # (F,3,2)
    rows = (2 * np.arange(num_faces)[:, None, None] + np.arange(2)[None, None, :]).repeat(3, axis=1)
    cols = np.broadcast_to(f[:, :, None], (num_faces, 3, 2))
    return sp.csr_matrix(
        (coeff.ravel(), (rows.ravel(), cols.ravel())), shape=(2 * num_faces, v.shape[0])
    )
