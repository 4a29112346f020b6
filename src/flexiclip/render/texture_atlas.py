"""Layer textures stacked into one atlas, read bilinearly with ``grid_sample``.

The ``L`` layer textures ``(L, 4, Ht, Wt)`` are stacked vertically with one row
of zeros above each layer (and one below the last), giving a ``(1, 4, Ha, Wt)``
image, ``Ha = L (Ht + 1) + 1``. Reads outside a layer therefore blend towards
transparent black exactly as ``grid_sample(padding_mode="zeros")`` would on the
layer alone, and one ``grid_sample`` call serves samples of every layer.

Texel ``j`` of a layer has its centre at canvas coordinate ``(j + 0.5) / s`` with
``s = Wt / canvas_size`` texels per canvas pixel (``align_corners=False``).
"""

from __future__ import annotations

import torch
from torch import Tensor


def build_atlas(textures: Tensor) -> Tensor:
    """Stack ``(L, 4, Ht, Wt)`` textures into a ``(1, 4, L (Ht + 1) + 1, Wt)`` atlas.

    The atlas is stored channels-last (``torch.channels_last``): a texel's four channels
    lie together, so a bilinear read touches two cache lines instead of eight.
    """
    L, C, Ht, Wt = textures.shape
    padded = torch.nn.functional.pad(textures, (0, 0, 1, 0))  # zero row above each layer
    atlas = padded.permute(1, 0, 2, 3).reshape(C, L * (Ht + 1), Wt)
    atlas = torch.nn.functional.pad(atlas, (0, 0, 0, 1))
    return atlas[None].contiguous(memory_format=torch.channels_last)


def rest_to_grid(affine: Tensor, layer: Tensor, layer_height: int, atlas_height: int, canvas_size: int) -> Tensor:
    """Compose canvas → rest affine maps with rest → atlas grid coordinates.

    Parameters
    ----------
    affine : Tensor
        ``(6, T)`` maps ``u = a0 x + a1 y + a2``, ``v = a3 x + a4 y + a5`` to rest
        canvas position.
    layer : Tensor
        ``(T,)`` int64 layer of each map.
    layer_height, atlas_height : int
        ``Ht`` and ``Ha`` of the atlas.
    canvas_size : int
        Canvas side in the rest positions' units.

    Returns
    -------
    Tensor
        ``(6, T)`` maps to ``grid_sample`` coordinates ``(gx, gy)`` in [-1, 1].
    """
    # Texel coordinate (centre-based) x_t = u * Wt / canvas_size - 0.5, which grid_sample
    # (align_corners=False) reaches at gx = (2 x_t + 1) / Wt - 1 = 2 u / canvas_size - 1.
    sx = 2.0 / canvas_size
    sy = 2.0 * (layer_height / canvas_size) / atlas_height
    oy = (2.0 + 2.0 * layer.to(affine.dtype) * (layer_height + 1)) / atlas_height - 1.0
    # rows (x sx, x sx, x sx − 1, x sy, x sy, x sy + oy) as one product and one sum: no row
    # selects, whose gradients would each be a zeroed (6, T) tensor to add up
    scale = affine.new_tensor([sx, sx, sx, sy, sy, sy])[:, None]
    offset = torch.zeros_like(affine)
    offset[2] = -1.0
    offset[5] = oy
    return affine * scale + offset


def sample_atlas(atlas: Tensor, gx: Tensor, gy: Tensor) -> Tensor:
    """``(4, S)`` bilinear premultiplied RGBA at grid coordinates ``gx, gy`` ``(S,)``.

    Differentiable in ``gx, gy`` (and in ``atlas`` if it requires grad).
    """
    grid = torch.stack([gx, gy], dim=-1).view(1, 1, -1, 2)
    out = torch.nn.functional.grid_sample(atlas, grid, mode="bilinear", padding_mode="zeros", align_corners=False)
    return out.view(atlas.shape[1], -1)


def visible_faces(faces: Tensor, rest: Tensor, face_layer: Tensor, alpha: Tensor, canvas_size: int) -> Tensor:
    """``(F,)`` bool: faces whose rest triangle can read a non-zero texture alpha.

    A sample maps inside its rest triangle and a bilinear read reaches the
    texels around it, so a face whose rest bounding box (grown to those
    texels) is fully transparent in its layer contributes nothing under any
    deformation and is dropped. ``alpha`` is ``(L, Ht, Wt)``.
    """
    if faces.numel() == 0:
        return torch.zeros(0, dtype=torch.bool)
    L, Ht, Wt = alpha.shape
    sat = torch.nn.functional.pad((alpha > 0).to(torch.int64).cumsum(1).cumsum(2), (1, 0, 1, 0))
    corners = rest[faces]  # (F, 3, 2)
    X = corners[..., 0] * (Wt / canvas_size) - 0.5
    Y = corners[..., 1] * (Ht / canvas_size) - 0.5
    x0 = torch.floor(X.amin(1)).clamp(0, Wt - 1).to(torch.int64)
    x1 = (torch.floor(X.amax(1)) + 1).clamp(0, Wt - 1).to(torch.int64) + 1
    y0 = torch.floor(Y.amin(1)).clamp(0, Ht - 1).to(torch.int64)
    y1 = (torch.floor(Y.amax(1)) + 1).clamp(0, Ht - 1).to(torch.int64) + 1
    flat = sat.flatten()
    stride = Wt + 1
    off = face_layer * ((Ht + 1) * stride)

    def at(yy: Tensor, xx: Tensor) -> Tensor:
        return flat[off + yy * stride + xx]

    return (at(y1, x1) - at(y0, x1) - at(y1, x0) + at(y0, x0)) > 0
