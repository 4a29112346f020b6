"""How faithfully FlexiClip reproduces an SVG clipart: textures and vector frames against resvg's render.

The reference is resvg's render of the original document, untouched except
for its size attributes, placed on the ``N × N`` canvas as an embedded SVG
``<image>`` (fitted, aspect kept, centred, as :func:`flexiclip.svg.canvas.viewbox_to_canvas`).
The figure is the mean absolute difference of premultiplied RGBA over all
pixels and the four channels, in 1/255 units (``mae_255``).
"""

from __future__ import annotations

import base64
from pathlib import Path

import numpy as np

from flexiclip.svg.names import SVG_NS
from flexiclip.svg.resvg_render import render_svg_string
from flexiclip.svg.security import parse_svg_safely, read_svg_bytes
from flexiclip.svg.source import to_string
from flexiclip.svg.style import fmt, parse_length, parse_numbers
from flexiclip.mesh.build_mesh import build_mesh


def reference_render(data: bytes, pixels: int, fallback_viewbox: tuple[float, float, float, float] | None = None,
                     name: str = "SVG") -> np.ndarray:
    """resvg's render of the original document fitted onto a ``pixels²`` canvas.

    Parameters
    ----------
    data : bytes
        The original SVG.
    pixels : int
        Canvas side ``N``.
    fallback_viewbox : tuple of float, optional
        View box used when the document has neither ``viewBox`` nor absolute
        ``width``/``height`` (FlexiClip then frames the drawing's bounds).
    name : str
        For messages.

    Returns
    -------
    np.ndarray
        ``(N, N, 4)`` float32 premultiplied RGBA.
    """
    root = parse_svg_safely(data, name)
    vb = parse_numbers(root.get("viewBox"))
    if len(vb) == 4 and vb[2] > 0 and vb[3] > 0:
        w, h = vb[2], vb[3]
    else:
        w = parse_length(root.get("width"), 0.0) or 0.0
        h = parse_length(root.get("height"), 0.0) or 0.0
        absolute = not any(str(root.get(k, "")).strip().endswith("%") for k in ("width", "height"))
        if not (w > 0 and h > 0 and absolute):
            if fallback_viewbox is None:
                raise ValueError(f"{name}: no viewBox or size; give fallback_viewbox")
            root.set("viewBox", " ".join(fmt(v) for v in fallback_viewbox))
            w, h = fallback_viewbox[2], fallback_viewbox[3]
    root.set("width", fmt(w))
    root.set("height", fmt(h))
    inner = base64.b64encode(to_string(root).encode()).decode()
    s = pixels / max(w, h)
    x, y = (pixels - s * w) / 2.0, (pixels - s * h) / 2.0
    wrapper = (
        f'<svg xmlns="{SVG_NS}" viewBox="0 0 {pixels} {pixels}" width="{pixels}" height="{pixels}">'
        f'<image x="{fmt(x)}" y="{fmt(y)}" width="{fmt(s * w)}" height="{fmt(s * h)}" '
        f'href="data:image/svg+xml;base64,{inner}"/></svg>'
    )
    return render_svg_string(wrapper, pixels, pixels, name)


def mae_255(a: np.ndarray, b: np.ndarray) -> float:
    """Mean absolute difference of two ``(H, W, 4)`` premultiplied RGBA images, × 255."""
    return float(np.abs(np.asarray(a, np.float64) - np.asarray(b, np.float64)).mean() * 255.0)


def _canvas_viewbox(canvas: np.ndarray, size: int) -> tuple[float, float, float, float]:
    inv = np.linalg.inv(canvas)
    return (float(inv[0, 2]), float(inv[1, 2]), float(size * inv[0, 0]), float(size * inv[0, 0]))


def svg_fidelity(path: Path | str, size: int = 256, supersample: int = 4, vector: bool = True) -> dict[str, object]:
    """Texture and vector-frame-0 errors of one SVG clipart against resvg's render of it.

    Parameters
    ----------
    path : Path or str
        SVG file (a rig beside it is used, else an automatic one).
    size, supersample : int
        Canvas side and texture factor; renders are ``size * supersample`` px.
    vector : bool
        Also build the mesh and measure ``frames/frame_000.svg`` at the rest pose.

    Returns
    -------
    dict
        ``file``, ``texture`` (the clipart's texture, layers composited),
        ``flat_texture`` (the flattened shapes alone, the first release's
        texture) and ``vector_frame0`` (when ``vector``), each ``mae_255``.
    """
    from flexiclip.clipart.load import load
    from flexiclip.export.svg.frames import frame_svg_string
    from flexiclip.svg.resvg_render import render_texture

    path = Path(path)
    clipart = load(path, size=size, supersample=supersample)
    n = size * supersample
    if clipart.source is None:
        raise ValueError(f"{path.name}: not an SVG clipart")
    ref = reference_render(read_svg_bytes(path), n, _canvas_viewbox(clipart.source.canvas, size), path.name)
    out: dict[str, object] = {
        "file": str(path),
        "texture": round(mae_255(clipart.texture, ref), 4),
        "flat_texture": round(mae_255(render_texture(clipart.shapes, size, supersample), ref), 4),
    }
    if vector:
        mesh = build_mesh(clipart)
        svg = frame_svg_string(clipart.shapes, mesh, mesh.vertices, size, source=clipart.source)
        out["vector_frame0"] = round(mae_255(render_svg_string(svg, n, n, path.name), ref), 4)
    return out
