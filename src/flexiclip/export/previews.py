"""Preview images of a run: a contact sheet of frames and a keypoint-trajectory plot."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from flexiclip.export.raster_video import to_uint8_frames
from flexiclip.io_utils import atomic_write


def contact_sheet(frames: np.ndarray, path: Path, columns: int = 6, gap: int = 4) -> Path:
    """Write a PNG grid of all frames, each labelled with its frame number.

    Parameters
    ----------
    frames : np.ndarray
        ``(N, H, W, 3)`` uint8, or float in [0, 1].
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
    return atomic_write(Path(path), lambda p: sheet.save(p, format="PNG"))


def trajectory_plot(
    background: np.ndarray,
    keypoints: np.ndarray,
    path: Path,
    edges: Sequence[tuple[int, int]] | np.ndarray | None = None,
    dpi: int = 150,
) -> Path:
    """Write a PNG of each keypoint's path over the clipart, coloured by time.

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
    dpi : int
        Resolution of the figure.

    Returns
    -------
    Path
        ``path``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    bg = to_uint8_frames(background)[0]
    kp = np.asarray(keypoints, dtype=np.float64)
    if kp.ndim != 3 or kp.shape[-1] != 2 or kp.shape[0] == 0:
        raise ValueError(f"keypoints must be (N, M, 2), got {kp.shape}")
    n, m, _ = kp.shape
    h, w = bg.shape[:2]
    fig = Figure(figsize=(6.0, 5.2), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.imshow(bg, extent=(0, w, h, 0), alpha=0.55, interpolation="lanczos")
    rest = kp[0]
    if edges is not None:
        for i, j in np.asarray(edges, dtype=np.int64).reshape(-1, 2):
            if 0 <= i < m and 0 <= j < m:
                ax.plot(rest[[i, j], 0], rest[[i, j], 1], color="0.35", lw=1.2, alpha=0.45, zorder=2)
    ax.scatter(rest[:, 0], rest[:, 1], s=14, facecolors="white", edgecolors="0.2", lw=0.8, zorder=3)
    cmap = "viridis"
    times = np.arange(n)
    mappable = None
    if n > 1:
        for k in range(m):
            seg = np.stack([kp[:-1, k], kp[1:, k]], axis=1)  # (N-1, 2, 2)
            lc = LineCollection(seg, cmap=cmap, lw=2.0, zorder=4)
            lc.set_array(times[:-1] + 0.5)
            lc.set_clim(0, n - 1)
            ax.add_collection(lc)
            mappable = lc
    pts = ax.scatter(kp[..., 0].ravel(), kp[..., 1].ravel(), c=np.repeat(times, m), cmap=cmap,
                     vmin=0, vmax=max(n - 1, 1), s=6, zorder=5)
    for k in range(m):
        ax.annotate(str(k), rest[k], textcoords="offset points", xytext=(3, 3), fontsize=6, color="0.1", zorder=6)
    margin = 0.03 * max(w, h)  # show trajectories that leave the canvas too
    ax.set_xlim(min(0.0, kp[..., 0].min() - margin), max(float(w), kp[..., 0].max() + margin))
    ax.set_ylim(max(float(h), kp[..., 1].max() + margin), min(0.0, kp[..., 1].min() - margin))
    ax.set_aspect("equal")
    ax.set_title(f"keypoint trajectories ({m} keypoints, {n} frames)", fontsize=9)
    ax.tick_params(labelsize=7)
    bar = fig.colorbar(mappable if mappable is not None else pts, ax=ax, fraction=0.046, pad=0.03)
    bar.set_label("frame", fontsize=8)
    bar.ax.tick_params(labelsize=7)
    fig.tight_layout()
    return atomic_write(Path(path), lambda p: fig.savefig(p, format="png"))
