"""Raster frames of a vector clipart, drawn from its vector frames by resvg.

For a vector clipart the exported raster frames (PNG, GIF, MP4) are resvg's
pictures of the frame documents written as ``frames/frame_k.svg``: every output
then shows the same shapes, in the same (document) paint order, with the same
paint, and the raster frame ``k`` is exactly resvg's render of ``frame_k.svg``.
The differentiable mesh renderer (:mod:`flexiclip.render.mesh_renderer`) stays
what training sees; docs/exports.md ("One picture in every output") has the rule.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from flexiclip.svg.resvg_render import render_svg_string


def rasterize_frame_texts(texts: Sequence[str], size: int) -> np.ndarray:
    """resvg's pictures of frame documents.

    Parameters
    ----------
    texts : sequence of str
        ``N`` standalone SVG documents (e.g. from
        :func:`~flexiclip.export.svg.frames.frame_svg_strings`).
    size : int
        Output side in pixels.

    Returns
    -------
    np.ndarray
        ``(N, size, size, 4)`` float32 premultiplied RGBA in [0, 1].
    """
    if not texts:
        raise ValueError("no frame documents given")
    return np.stack([render_svg_string(t, int(size), int(size), name=f"frame {i}") for i, t in enumerate(texts)])


def over_background(premultiplied: np.ndarray, background: Sequence[float]) -> np.ndarray:
    """``(N, H, W, 3)`` uint8: ``(N, H, W, 4)`` premultiplied RGBA composited over an RGB colour in [0, 1]."""
    bg = np.asarray(background, dtype=np.float32).reshape(1, 1, 1, 3)
    rgb = premultiplied[..., :3] + (1.0 - premultiplied[..., 3:4]) * bg
    out: np.ndarray = (np.clip(rgb, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
    return out


def to_straight_rgba(premultiplied: np.ndarray) -> np.ndarray:
    """``(N, H, W, 4)`` uint8 straight-alpha RGBA of ``(N, H, W, 4)`` premultiplied RGBA in [0, 1].

    Fully transparent pixels carry white, so a reader that drops alpha still sees white
    (as the mesh renderer's export frames do).
    """
    alpha = np.clip(premultiplied[..., 3:4], 0.0, 1.0)
    safe = np.maximum(alpha, 1e-12)
    rgb = np.where(alpha > 0, premultiplied[..., :3] / safe, 1.0)
    out: np.ndarray = (np.clip(np.concatenate([rgb, alpha], axis=-1), 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
    return out
