"""``mesh.png``: the rest mesh, keypoints and skeleton drawn over the clipart."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flexiclip.clipart.clipart import Clipart
from flexiclip.io_utils import atomic_write
from flexiclip.mesh.mesh import Mesh


def composite_over_white(texture: np.ndarray) -> np.ndarray:
    """``(H, W, 4)`` premultiplied RGBA → ``(H, W, 3)`` RGB over white, float in [0, 1]."""
    return np.clip(texture[..., :3] + (1.0 - texture[..., 3:4]), 0.0, 1.0)


def write_mesh_preview(clipart: Clipart, mesh: Mesh, path: Path, scale: int = 3) -> Path:
    """Draw the mesh (one colour per layer), skeleton and numbered keypoints over the clipart.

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
