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

from flexiclip.svg.resvg_render import render_svg_rgba8


def rasterize_frame_texts(texts: Sequence[str], size: int) -> np.ndarray:
    """resvg's pictures of frame documents, as the exported raster frames hold them.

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
        ``(N, size, size, 4)`` uint8 straight-alpha RGBA, resvg's pixels unchanged except that
        fully transparent ones carry white, so a reader that drops alpha still sees white (as
        the mesh renderer's export frames do).
    """
    if not texts:
        raise ValueError("no frame documents given")
    frames = np.stack([render_svg_rgba8(t, int(size), int(size), name=f"frame {i}") for i, t in enumerate(texts)])
    frames[..., :3][frames[..., 3] == 0] = 255
    return frames
