"""Rasterising SVG text (or shapes) with resvg: premultiplied RGBA textures, PNG bytes."""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np
import resvg_py
from PIL import Image

from flexiclip.errors import InputError
from flexiclip.svg.conditions import LANGUAGES
from flexiclip.svg.shape import SvgShape
from flexiclip.svg.write import shapes_to_svg_string


def premultiply(rgba: np.ndarray) -> np.ndarray:
    """``(H, W, 4)`` uint8 straight RGBA → float32 premultiplied RGBA in [0, 1]."""
    out = rgba.astype(np.float32)
    out /= 255.0  # (in place: one 16 MB array less for a 1024² texture)
    out[..., :3] *= out[..., 3:4]
    return out


def resvg_png(svg: str, name: str = "SVG", *, width: int | None = None, height: int | None = None,
              zoom: float | None = None, background: str | None = None) -> bytes:
    """PNG bytes of SVG markup drawn by resvg, system fonts skipped.

    Lengths in physical units use 96 dpi (as :func:`flexiclip.svg.style.parse_length`),
    and ``systemLanguage`` tests use :data:`flexiclip.svg.conditions.LANGUAGES`.

    Parameters
    ----------
    svg : str
        The document.
    name : str
        File name for messages.
    width, height : int, optional
        Output size in pixels (resvg keeps the document's aspect ratio).
    zoom : float, optional
        Scale factor instead of a size.
    background : str, optional
        CSS colour under the drawing (transparent by default).

    Raises
    ------
    InputError
        If resvg cannot render the document.
    """
    try:
        return bytes(resvg_py.svg_to_bytes(svg_string=svg, skip_system_fonts=True, width=width, height=height,
                                           zoom=zoom, background=background, dpi=96.0,
                                           languages=list(LANGUAGES)))
    except ValueError as exc:
        raise InputError(f"{name}: cannot be rendered ({str(exc).splitlines()[0][:120]})") from None


def render_svg_rgba8(svg: str, width: int, height: int, name: str = "SVG") -> np.ndarray:
    """Render SVG markup with resvg at ``width × height`` pixels, as resvg's PNG holds it.

    Returns
    -------
    np.ndarray
        ``(height, width, 4)`` uint8 straight-alpha RGBA (transparent where nothing is drawn,
        and where the document's aspect ratio leaves the canvas empty).

    Raises
    ------
    InputError
        If resvg cannot render the document.
    """
    png = resvg_png(svg, name, width=int(width), height=int(height))
    with Image.open(io.BytesIO(png)) as im:
        rgba = np.asarray(im.convert("RGBA"))
    if rgba.shape[:2] != (height, width):  # resvg keeps the document's aspect ratio
        canvas = np.zeros((height, width, 4), dtype=np.uint8)
        h, w = min(height, rgba.shape[0]), min(width, rgba.shape[1])
        canvas[:h, :w] = rgba[:h, :w]
        rgba = canvas
    return rgba


def render_svg_string(svg: str, width: int, height: int, name: str = "SVG") -> np.ndarray:
    """Render SVG markup with resvg at ``width × height`` pixels.

    Returns
    -------
    np.ndarray
        ``(height, width, 4)`` float32 premultiplied RGBA in [0, 1].

    Raises
    ------
    InputError
        If resvg cannot render the document.
    """
    return premultiply(render_svg_rgba8(svg, width, height, name))


def render_texture(
    shapes: Sequence[SvgShape],
    size: int,
    supersample: int,
    subset: Sequence[int] | None = None,
) -> np.ndarray:
    """Texture of ``shapes`` (or of ``subset`` of them) at ``size * supersample`` px.

    Parameters
    ----------
    shapes : sequence of SvgShape
        Shapes in canvas pixels, drawn in order.
    size : int
        Canvas side in pixels.
    supersample : int
        Resolution factor.
    subset : sequence of int, optional
        Indices of the shapes to draw (document order kept); all by default.

    Returns
    -------
    np.ndarray
        ``(H, W, 4)`` float32 premultiplied RGBA, ``H = W = size * supersample``.
    """
    n = int(size) * int(supersample)
    if not shapes or (subset is not None and len(subset) == 0):
        return np.zeros((n, n, 4), dtype=np.float32)
    svg = shapes_to_svg_string(shapes, size, subset=subset)
    return render_svg_string(svg, n, n)


def downsample(texture: np.ndarray, factor: int) -> np.ndarray:
    """Box-filter ``(H, W, C)`` by an integer ``factor`` → ``(H/f, W/f, C)`` (premultiplied-safe).

    Sums every ``factor``-th row, then every ``factor``-th column, as strided adds: a third of the
    time of a ``mean`` over the reshaped blocks' two axes (8 against 24 ms for a 1024² RGBA texture).
    """
    h, w, c = texture.shape
    if factor == 1:
        return texture
    rows = texture[0::factor].copy()
    for i in range(1, factor):
        rows += texture[i::factor]
    blocks = rows.reshape(h // factor, w // factor, factor, c)
    small: np.ndarray = blocks[:, :, 0].copy()
    for j in range(1, factor):
        small += blocks[:, :, j]
    small *= 1.0 / (factor * factor)
    return small
