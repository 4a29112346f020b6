"""Preview images: a contact sheet of frames, a keypoint-trajectory plot (Pillow) and ``mesh.png``.

``mesh.png`` (:func:`write_mesh_preview`) draws the rest mesh, keypoints and skeleton
over the clipart with matplotlib, imported only when it is drawn.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from flexiclip.clipart.clipart import Clipart
from flexiclip.export.raster import PNG_COMPRESS_LEVEL, to_uint8_frames
from flexiclip.io_utils import atomic_write
from flexiclip.mesh.mesh import Mesh
from flexiclip.svg.resvg_render import downsample


def contact_sheet(frames: np.ndarray, path: Path, columns: int = 6, gap: int = 4) -> Path:
    """Write a PNG grid of all frames, each labelled with its frame number.

    Parameters
    ----------
    frames : np.ndarray
        The frames (see :func:`~flexiclip.export.raster.to_uint8_frames`).
    path : Path
        Output PNG.
    columns : int
        Frames per row (default 6).
    gap : int
        Grey gutter between frames, pixels.

    Returns
    -------
    Path
        ``path``.
    """
    if columns < 1:
        raise ValueError(f"columns must be >= 1, got {columns}")
    f = to_uint8_frames(frames)
    n, h, w, _ = f.shape
    cols = min(columns, n)
    rows = -(-n // cols)
    sheet = Image.new("RGB", (cols * w + (cols + 1) * gap, rows * h + (rows + 1) * gap), (200, 200, 200))
    draw = ImageDraw.Draw(sheet)
    font = ImageFont.load_default(size=max(10, h // 16))
    for i, frame in enumerate(f):
        x = gap + (i % cols) * (w + gap)
        y = gap + (i // cols) * (h + gap)
        sheet.paste(Image.fromarray(frame), (x, y))
        label = str(i)
        box = draw.textbbox((x + 3, y + 2), label, font=font)
        draw.rectangle((box[0] - 2, box[1] - 1, box[2] + 2, box[3] + 1), fill=(255, 255, 255))
        draw.text((x + 3, y + 2), label, fill=(0, 0, 0), font=font)
    return atomic_write(Path(path), lambda p: sheet.save(p, format="PNG", compress_level=PNG_COMPRESS_LEVEL))


#: Nine samples of matplotlib's ``viridis`` colour map (0 → 1), interpolated linearly.
_VIRIDIS = np.array([(68, 1, 84), (71, 44, 122), (59, 81, 139), (44, 113, 142), (33, 144, 141),
                     (39, 173, 129), (92, 200, 99), (170, 220, 50), (253, 231, 37)], dtype=np.float64)


def viridis(values: np.ndarray) -> np.ndarray:
    """``(...)`` values in [0, 1] → ``(..., 3)`` uint8 RGB of the viridis colour map."""
    x = np.clip(np.asarray(values, dtype=np.float64), 0.0, 1.0) * (len(_VIRIDIS) - 1)
    i = np.minimum(np.floor(x).astype(np.int64), len(_VIRIDIS) - 2)
    f = (x - i)[..., None]
    return np.round(_VIRIDIS[i] * (1.0 - f) + _VIRIDIS[i + 1] * f).astype(np.uint8)


def trajectory_plot(
    background: np.ndarray,
    keypoints: np.ndarray,
    path: Path,
    edges: Sequence[tuple[int, int]] | np.ndarray | None = None,
    width: int = 720,
) -> Path:
    """Write a PNG of each keypoint's path over the clipart, coloured by time.

    The faded first frame, the rig at the first frame's pose (grey edges, white
    dots, numbered), each keypoint's path as a line from dark violet (frame 0) to
    yellow (last frame, the viridis map) with a dot per frame, and a colour bar.
    The view grows to show paths that leave the canvas. Drawn with Pillow at
    twice the size and downsampled (anti-aliased).

    Parameters
    ----------
    background : np.ndarray
        ``(H, W, 3)`` uint8 or float image (e.g. the first frame), canvas pixels.
    keypoints : np.ndarray
        ``(N, M, 2)`` keypoint positions per frame (canvas pixels).
    path : Path
        Output PNG.
    edges : sequence of (int, int), optional
        Skeleton edges, drawn faintly at the rest (first-frame) pose.
    width : int
        Width in pixels of the plot area (the colour bar and title come on top).

    Returns
    -------
    Path
        ``path``.
    """
    bg = to_uint8_frames(background)[0]
    kp = np.asarray(keypoints, dtype=np.float64)
    if kp.ndim != 3 or kp.shape[-1] != 2 or kp.shape[0] == 0:
        raise ValueError(f"keypoints must be (N, M, 2), got {kp.shape}")
    if not np.isfinite(kp).all():
        raise ValueError("keypoints must be finite")
    n, m, _ = kp.shape
    h, w = bg.shape[:2]
    margin = 0.03 * max(w, h)  # show trajectories that leave the canvas too
    x0, x1 = min(0.0, kp[..., 0].min() - margin), max(float(w), kp[..., 0].max() + margin)
    y0, y1 = min(0.0, kp[..., 1].min() - margin), max(float(h), kp[..., 1].max() + margin)
    ss = 2  # drawn at twice the size, then downsampled
    scale = ss * width / (x1 - x0)
    plot_w, plot_h = round((x1 - x0) * scale), round((y1 - y0) * scale)
    top, bar_w, gap = 28 * ss, 14 * ss, 12 * ss
    image = Image.new("RGB", (plot_w + 2 * gap + bar_w + 40 * ss, plot_h + top + gap), (255, 255, 255))
    faded = (255 - 0.55 * (255 - bg.astype(np.float64)) + 0.5).astype(np.uint8)  # 55 % over white
    # (bicubic: a faded backdrop, blown up about 5x; Lanczos took 3x as long for no visible gain)
    canvas = Image.fromarray(faded).resize((round(w * scale), round(h * scale)), Image.Resampling.BICUBIC)
    image.paste(canvas, (round(-x0 * scale), top + round(-y0 * scale)))
    draw = ImageDraw.Draw(image)

    def xy(p: np.ndarray) -> tuple[float, float]:
        return (float(p[0] - x0) * scale, top + float(p[1] - y0) * scale)

    draw.rectangle((0, top, plot_w - 1, top + plot_h - 1), outline=(120, 120, 120), width=ss)
    rest = kp[0]
    if edges is not None:
        for i, j in np.asarray(edges, dtype=np.int64).reshape(-1, 2):
            if 0 <= i < m and 0 <= j < m:
                draw.line([xy(rest[i]), xy(rest[j])], fill=(165, 165, 165), width=round(1.5 * ss))
    for k in range(m):  # the rest pose under the paths
        x, y = xy(rest[k])
        r = 3.5 * ss
        draw.ellipse((x - r, y - r, x + r, y + r), fill=(255, 255, 255), outline=(50, 50, 50), width=ss)
    colours = viridis(np.arange(n) / max(n - 1, 1))
    if n > 1:
        seg = viridis((np.arange(n - 1) + 0.5) / max(n - 1, 1))
        for k in range(m):
            for t in range(n - 1):
                draw.line([xy(kp[t, k]), xy(kp[t + 1, k])], fill=tuple(int(c) for c in seg[t]), width=2 * ss)
    dot = 2.2 * ss
    for t in range(n):
        for k in range(m):
            x, y = xy(kp[t, k])
            draw.ellipse((x - dot, y - dot, x + dot, y + dot), fill=tuple(int(c) for c in colours[t]))
    font = ImageFont.load_default(size=11 * ss)
    for k in range(m):
        x, y = xy(rest[k])
        draw.text((x + 4 * ss, y - 15 * ss), str(k), fill=(25, 25, 25), font=font)
    draw.text((4 * ss, 6 * ss), f"keypoint trajectories ({m} keypoints, {n} frames)", fill=(0, 0, 0), font=font)
    # colour bar: frame 0 at the bottom, the last frame at the top
    bx = plot_w + gap
    ramp = viridis(np.linspace(1.0, 0.0, plot_h))[:, None, :].repeat(bar_w, axis=1)
    image.paste(Image.fromarray(ramp), (bx, top))
    draw.rectangle((bx, top, bx + bar_w - 1, top + plot_h - 1), outline=(80, 80, 80), width=ss)
    for label, y in ((str(n - 1), top), ("0", top + plot_h - 11 * ss)):
        draw.text((bx + bar_w + 4 * ss, y), label, fill=(0, 0, 0), font=font)
    draw.text((bx + bar_w + 4 * ss, top + plot_h // 2 - 6 * ss), "frame", fill=(0, 0, 0), font=font)
    # the mean of each ss x ss block (the supersampling's box filter)
    final = image.reduce(ss, box=(0, 0, image.width // ss * ss, image.height // ss * ss))
    return atomic_write(Path(path), lambda p: final.save(p, format="PNG", compress_level=PNG_COMPRESS_LEVEL))


def composite_over_white(texture: np.ndarray) -> np.ndarray:
    """``(H, W, 4)`` premultiplied RGBA → ``(H, W, 3)`` RGB over white, float in [0, 1]."""
    return np.clip(texture[..., :3] + (1.0 - texture[..., 3:4]), 0.0, 1.0)


def rest_picture(texture: np.ndarray, size: int) -> np.ndarray:
    """The clipart at rest over white, ``size`` px square: ``rest.png``.

    Parameters
    ----------
    texture : np.ndarray
        ``(H, W, 4)`` premultiplied RGBA in [0, 1] covering the canvas (a clipart's
        supersampled texture).
    size : int
        Output side in pixels.

    Returns
    -------
    np.ndarray
        ``(size, size, 3)`` uint8. A texture ``k`` times the size is averaged over its
        ``k × k`` blocks before it is composited (the composite is linear in premultiplied
        colour, so this is the mean of the composited texels: a box filter, as resvg's
        coverage); any other texture size is composited and resized with Lanczos.
    """
    tex = np.asarray(texture, dtype=np.float32)
    h, w = tex.shape[:2]
    k = h // size
    if h == w and k >= 1 and k * size == h:
        return (composite_over_white(downsample(tex, k)) * 255 + 0.5).astype(np.uint8)
    full = (composite_over_white(tex) * 255 + 0.5).astype(np.uint8)
    return np.asarray(Image.fromarray(full).resize((size, size), Image.Resampling.LANCZOS))


def write_mesh_preview(clipart: Clipart, mesh: Mesh, path: Path, scale: int = 3,
                       labels: Sequence[tuple[str, tuple[float, float]]] = ()) -> Path:
    """Draw the mesh (one colour per layer), skeleton, numbered keypoints and part labels over the clipart.

    Parameters
    ----------
    clipart : Clipart
        Supplies the background texture and the rig (keypoints ``(M, 2)``, edges ``(E, 2)``).
    mesh : Mesh
        Rest mesh to draw.
    path : Path
        PNG to write (atomically).
    scale : int
        Output is ``size * scale`` pixels square.
    labels : sequence of (str, (float, float))
        Body-part names and where to write them, canvas pixels (e.g.
        :func:`~flexiclip.rig.label_positions.part_label_positions`).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    size = clipart.size
    px = size * scale
    fig = plt.figure(figsize=(px / 100, px / 100), dpi=100)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.imshow(composite_over_white(clipart.texture), extent=(0, size, size, 0), interpolation="bilinear")
    colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf"]
    for layer in range(mesh.num_layers):
        faces = mesh.faces[mesh.face_layer == layer]
        if len(faces):
            ax.triplot(mesh.vertices[:, 0], mesh.vertices[:, 1], faces,
                       color=colours[layer % len(colours)], linewidth=0.35, alpha=0.55)
    kp = clipart.rig.keypoints
    for i, j in clipart.rig.edges:
        ax.plot(kp[[i, j], 0], kp[[i, j], 1], color="#ff9900", linewidth=2.5, alpha=0.9, solid_capstyle="round")
    ax.scatter(kp[:, 0], kp[:, 1], s=36, c="#e6194b", edgecolors="white", linewidths=1.0, zorder=3)
    for i, (x, y) in enumerate(kp):
        ax.annotate(str(i), (x, y), xytext=(4, -4), textcoords="offset points", fontsize=9,
                    color="black", weight="bold", zorder=4,
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.75))
    for text, (x, y) in labels:
        ax.annotate(text, (x, y), ha="center", va="center", fontsize=8, color="#1a1a80", style="italic",
                    zorder=5, bbox=dict(boxstyle="round,pad=0.2", fc="#fffbe6", ec="#1a1a80", lw=0.5, alpha=0.85))
    ax.set_xlim(0, size)
    ax.set_ylim(size, 0)
    ax.axis("off")
    ax.set_title(f"{mesh.num_faces} faces, {mesh.num_vertices} vertices, {len(kp)} keypoints",
                 fontsize=9, y=0.005, loc="left")
    try:
        atomic_write(Path(path), lambda p: fig.savefig(p, format="png", dpi=100))
    finally:
        plt.close(fig)
    return Path(path)
