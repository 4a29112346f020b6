"""GD, geometric deviation of the deformed meshes from the rest mesh."""

from __future__ import annotations

import numpy as np

from flexiclip.metrics._arrays import ArrayLike, as_points, to_numpy


def _edge_lengths(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Lengths of the edges ``(a→b, b→c, c→a)`` of every face.

    Parameters
    ----------
    vertices : np.ndarray
        ``(..., V, 2)`` positions.
    faces : np.ndarray
        ``(F, 3)`` vertex indices.

    Returns
    -------
    np.ndarray
        ``(..., F, 3)`` edge lengths, same unit as ``vertices``.
    """
    tri = vertices[..., faces, :]  # (..., F, 3, 2)
    edges = np.roll(tri, -1, axis=-2) - tri
    return np.linalg.norm(edges, axis=-1)


def geometric_deviation(vertices: ArrayLike, rest: ArrayLike, faces: ArrayLike) -> float:
    """Geometric deviation GD, in percent; **lower keeps the shape better**.

    For frame ``t`` and triangle ``f`` with edge lengths ``ℓ_t(f, k)``
    (``k = 1..3``) and rest lengths ``ℓ_0(f, k)``,

    ``gd_t(f) = mean_k |ℓ_t(f, k) / ℓ_0(f, k) − 1|``

    and ``GD = 100 · mean_{t, f} gd_t(f)`` over **all** ``N`` frames and ``F``
    triangles. Rigid motions give 0; a uniform scaling by ``s`` of every frame
    gives ``100 · |s − 1|`` (exactly 100 % for ``s = 2``).

    Parameters
    ----------
    vertices : array-like or torch.Tensor
        ``(N, V, 2)`` deformed vertex positions per frame, canvas pixels.
    rest : array-like or torch.Tensor
        ``(V, 2)`` rest vertex positions, canvas pixels.
    faces : array-like or torch.Tensor
        ``(F, 3)`` integer vertex indices into ``0..V−1``.

    Returns
    -------
    float
        GD in percent, ``≥ 0``.

    Raises
    ------
    ValueError
        On mismatched shapes, non-integer or out-of-range faces, or a rest
        triangle with a zero-length edge (its ratio is undefined).
    """
    v = as_points(vertices, "vertices", 3, "(N, V, 2)")
    r = as_points(rest, "rest", 2, "(V, 2)")
    f = to_numpy(faces)
    if v.shape[1] != r.shape[0]:
        raise ValueError(f"vertices {v.shape} and rest {r.shape} must have the same V")
    if f.ndim != 2 or f.shape[1] != 3 or f.shape[0] == 0:
        raise ValueError(f"faces must have shape (F, 3) with F > 0, got {f.shape}")
    if not np.issubdtype(f.dtype, np.integer):
        raise ValueError(f"faces must hold integer vertex indices, got dtype {f.dtype}")
    if f.min() < 0 or f.max() >= r.shape[0]:
        raise ValueError(
            f"faces index vertices {int(f.min())}..{int(f.max())}, outside 0..{r.shape[0] - 1}"
        )
    f = f.astype(np.int64, copy=False)
    rest_len = _edge_lengths(r, f)  # (F, 3)
    if np.any(rest_len <= 0.0):
        bad = int(np.count_nonzero(np.any(rest_len <= 0.0, axis=1)))
        raise ValueError(f"rest mesh has {bad} triangle(s) with a zero-length edge")
    ratio = _edge_lengths(v, f) / rest_len  # (N, F, 3)
    return 100.0 * float(np.abs(ratio - 1.0).mean())
