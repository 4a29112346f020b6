"""Raster clipart (PNG / WebP / JPEG) → premultiplied RGBA texture on the canvas.

The alpha channel gives the silhouette. An image without transparency (a JPEG,
or a PNG that is fully opaque) gets its background keyed out: near-white pixels
connected to the image border become transparent, the anti-aliased edge gets
a soft alpha estimated against the nearby drawing colour, and colour is
un-matted from white so no white fringe remains. White areas enclosed by the
drawing (eyes, teeth) stay opaque.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageOps, UnidentifiedImageError

from flexiclip.errors import InputError

#: Largest accepted raster, in pixels (about 64 megapixels).
MAX_RASTER_PIXELS = 64 * 1024 * 1024
#: Whiteness ``1 - min(r, g, b)`` below which a pixel is pure background.
KEY_SOLID = 0.04
#: Whiteness below which a border-connected pixel belongs to the background.
KEY_BACKGROUND = 0.16
#: Width in pixels of the anti-aliased band whose alpha is estimated.
EDGE_PX = 2


def key_white_background(rgb: np.ndarray) -> np.ndarray:
    """Key out the near-white background of an opaque image.

    The background is the set of near-white pixels (``1 - min(rgb) <
    KEY_BACKGROUND``) connected to the image border. Within ``EDGE_PX`` pixels
    of it, each pixel is modelled as a blend ``c = a F + (1 - a) white`` of
    the nearest foreground colour ``F``, so ``a = <1 - c, 1 - F> / |1 - F|²``
    (least squares); background further from the drawing, and pixels whiter
    than ``KEY_SOLID``, get ``a = 0``. Colour is un-matted from white.
    Near-white areas enclosed by the drawing are not background and stay opaque.

    Parameters
    ----------
    rgb : np.ndarray
        ``(H, W, 3)`` float32 straight RGB in [0, 1].

    Returns
    -------
    np.ndarray
        ``(H, W, 4)`` float32 premultiplied RGBA.
    """
    from scipy import ndimage  # here, not at module level: ~0.25 s that SVG inputs never need

    whiteness = 1.0 - rgb.min(axis=2)
    candidate = whiteness < KEY_BACKGROUND
    labels, _ = ndimage.label(candidate)
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    background = np.isin(labels, border[border > 0])
    enclosed_white = candidate & ~background
    zone = ndimage.binary_dilation(background, iterations=EDGE_PX) & ~enclosed_white
    alpha = np.ones(whiteness.shape, dtype=np.float32)
    if zone.all():  # nothing but background
        return np.zeros(rgb.shape[:2] + (4,), dtype=np.float32)
    dist, (iy, ix) = ndimage.distance_transform_edt(zone, return_indices=True)
    u = 1.0 - rgb
    v = 1.0 - rgb[iy, ix]  # nearest foreground colour's distance from white
    vv = (v * v).sum(axis=2)
    ramp = np.clip((whiteness - KEY_SOLID) / (KEY_BACKGROUND - KEY_SOLID), 0.0, 1.0)
    estimate = np.where(vv > 1e-2, (u * v).sum(axis=2) / np.maximum(vv, 1e-2), ramp)
    alpha[zone] = np.clip(estimate[zone], 0.0, 1.0)
    alpha[background & ((dist > EDGE_PX + 0.5) | (whiteness < KEY_SOLID))] = 0.0
    color = np.clip(rgb - (1.0 - alpha)[..., None], 0.0, None)
    color = np.minimum(color, alpha[..., None])
    return np.concatenate([color, alpha[..., None]], axis=2).astype(np.float32)


def _open_rgba(path: Path) -> np.ndarray:
    """Decode an image file to ``(h, w, 4)`` uint8 straight RGBA (EXIF orientation applied)."""
    try:
        with Image.open(path) as im:
            w, h = im.size
            if w * h > MAX_RASTER_PIXELS:
                raise InputError(f"{path.name} is {w}x{h} pixels, over the {MAX_RASTER_PIXELS // 2**20} MP limit; "
                                 "downscale it first")
            im = ImageOps.exif_transpose(im)
            has_alpha = "A" in im.getbands() or "transparency" in im.info
            rgba = np.asarray(im.convert("RGBA"))
    except (UnidentifiedImageError, Image.DecompressionBombError, OSError, SyntaxError, ValueError) as exc:
        raise InputError(f"{path.name}: not a readable PNG/WebP/JPEG image ({type(exc).__name__})") from None
    if not has_alpha:
        rgba = rgba.copy()
        rgba[..., 3] = 255
    return rgba


def _resize_channels(image: np.ndarray, width: int, height: int) -> np.ndarray:
    """Resize ``(h, w, C)`` float32 channel by channel (Lanczos, antialiased)."""
    chans = [
        np.asarray(Image.fromarray(np.ascontiguousarray(image[..., c], dtype=np.float32)).resize(
            (width, height), Image.Resampling.LANCZOS))
        for c in range(image.shape[2])
    ]
    return np.stack(chans, axis=2)


def load_raster(path: Path, size: int, supersample: int) -> np.ndarray:
    """Load a raster clipart as a texture centred on the canvas.

    Parameters
    ----------
    path : Path
        PNG, WebP or JPEG file.
    size : int
        Canvas side in pixels.
    supersample : int
        Texture resolution factor.

    Returns
    -------
    np.ndarray
        ``(N, N, 4)`` float32 premultiplied RGBA in [0, 1], ``N = size *
        supersample``; the image is scaled to fit (aspect kept) and centred.

    Raises
    ------
    InputError
        If the file cannot be decoded as an image or is too large.
    """
    path = Path(path)
    rgba8 = _open_rgba(path)
    straight = rgba8.astype(np.float32) / 255.0
    if straight[..., 3].min() >= 1.0:
        prem = key_white_background(straight[..., :3])
    else:
        prem = straight.copy()
        prem[..., :3] *= prem[..., 3:4]
    h, w = prem.shape[:2]
    n = int(size) * int(supersample)
    scale = n / max(h, w)
    new_w, new_h = max(1, min(n, round(w * scale))), max(1, min(n, round(h * scale)))
    if (new_w, new_h) != (w, h):
        prem = _resize_channels(prem, new_w, new_h)
    prem = np.clip(prem, 0.0, 1.0)
    prem[..., :3] = np.minimum(prem[..., :3], prem[..., 3:4])
    out = np.zeros((n, n, 4), dtype=np.float32)
    x0, y0 = (n - new_w) // 2, (n - new_h) // 2
    out[y0 : y0 + new_h, x0 : x0 + new_w] = prem
    return out
