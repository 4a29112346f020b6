"""Ordering and compositing the samples of pixels covered by several faces.

Where faces overlap (a layer in front of another, a fold, a limb swung across
the body, a pixel centre exactly on a shared edge) every covering face
contributes, composited front to back: higher layer first; within a layer the
face turned further from its rest orientation (in bins of :data:`TURN_BIN`),
then the higher face index. A face's transparent margin therefore never hides
what lies beneath it, an opaque top layer hides everything below, and a limb of
a single-layer drawing raised across the head is drawn whole over it instead of
interleaving with it triangle by triangle.

A pixel centre on an edge shared by two faces of the same layer maps to the
same rest point in both; such duplicates are dropped so the texture is not
composited twice.
"""

from __future__ import annotations

import torch
from torch import Tensor

#: Rest positions closer than this (canvas pixels) in the same layer count as one sample.
SAME_REST_POINT = 1e-3

#: Width (radians, 5°) of the turn bins that order overlapping faces of one layer.
TURN_BIN = 0.08726646259971647


@torch.no_grad()
def order_overlapping(
    pixel: Tensor, layer: Tensor, face: Tensor, rest_u: Tensor, rest_v: Tensor
) -> tuple[Tensor, Tensor]:
    """Front-to-back order of the samples of multiply covered pixels.

    Parameters
    ----------
    pixel : Tensor
        ``(S,)`` int64 sample-pixel id of each sample.
    layer, face : Tensor
        ``(S,)`` int64 layer and priority within the layer (higher in front; the
        renderer passes ``turn bin · F + face index``).
    rest_u, rest_v : Tensor
        ``(S,)`` rest position each sample maps to (for de-duplication).

    Returns
    -------
    tuple of Tensor
        ``(keep, depth)``: ``keep`` ``(K,)`` int64 indices into the samples,
        sorted by pixel and front to back; ``depth`` ``(K,)`` int64 position of
        each kept sample in its pixel's stack (0 = front).
    """
    device = pixel.device
    n = pixel.shape[0]
    if n == 0:
        empty = torch.zeros(0, dtype=torch.int64, device=device)
        return empty, empty
    # Group by (pixel, layer), then by rest position, to find coincident samples.
    order = torch.argsort(rest_u, stable=True)
    group = pixel * (int(layer.max()) + 1) + layer
    order = order.index_select(0, torch.argsort(group.index_select(0, order), stable=True))
    g, u, v = (t.index_select(0, order) for t in (group, rest_u, rest_v))
    dup = torch.zeros(n, dtype=torch.bool, device=device)
    dup[1:] = (g[1:] == g[:-1]) & ((u[1:] - u[:-1]).abs() < SAME_REST_POINT) & (
        (v[1:] - v[:-1]).abs() < SAME_REST_POINT
    )
    kept = order.index_select(0, torch.nonzero(~dup).squeeze(1))
    # Front to back: descending (layer, face) inside each pixel.
    prio = layer.index_select(0, kept) * (int(face.max()) + 1) + face.index_select(0, kept)
    kept = kept.index_select(0, torch.argsort(prio, descending=True, stable=True))
    kept = kept.index_select(0, torch.argsort(pixel.index_select(0, kept), stable=True))
    p = pixel.index_select(0, kept)
    first = torch.ones_like(p, dtype=torch.bool)
    first[1:] = p[1:] != p[:-1]
    idx = torch.arange(p.shape[0], device=device)
    start = torch.cummax(torch.where(first, idx, torch.zeros_like(idx)), dim=0).values
    return kept, idx - start


def transmittance(alpha: Tensor, depth: Tensor) -> Tensor:
    """Light reaching each sample through the samples in front of it.

    Parameters
    ----------
    alpha : Tensor
        ``(K,)`` sample alpha, samples sorted by pixel and front to back.
    depth : Tensor
        ``(K,)`` int64 position in the pixel's stack (0 = front), as returned by
        :func:`order_overlapping`.

    Returns
    -------
    Tensor
        ``(K,)`` ``T_k = prod_{j in front of k} (1 - alpha_j)``, differentiable in
        ``alpha``.
    """
    T = torch.ones_like(alpha)
    if alpha.shape[0] == 0:
        return T
    for d in range(1, int(depth.max()) + 1):
        idx = torch.nonzero(depth == d).squeeze(1)
        prev = idx - 1
        T = T.index_copy(0, idx, T.index_select(0, prev) * (1.0 - alpha.index_select(0, prev)))
    return T
