"""Writing the run folder of DESIGN.md from the optimised motion."""

from __future__ import annotations

import dataclasses
import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from flexiclip.export.animated_svg import write_animated_svg
from flexiclip.export.mesh_preview import composite_over_white
from flexiclip.export.previews import contact_sheet, trajectory_plot
from flexiclip.export.raster_video import rasterize_svg_frames, write_gif, write_mp4, write_png_frames
from flexiclip.export.svg_frames import write_svg_frames
from flexiclip.io_utils import atomic_write, atomic_write_text, inside
from flexiclip.mesh.mesh_io import save_mesh_npz
from flexiclip.render.mesh_renderer import MeshRenderer
from flexiclip.rig.rig_json import save_rig_json
from flexiclip.train.components import Components
from flexiclip.train.config import RunConfig

log = logging.getLogger(__name__)


@dataclass
class RunOutputs:
    """Paths of the main outputs."""

    gif: Path
    mp4: Path
    svg: Path | None
    contact_sheet: Path
    trajectories: Path


def to_uint8(rgb: torch.Tensor) -> np.ndarray:
    """``(N, 3, H, W)`` float in [0, 1] → ``(N, H, W, 3)`` uint8."""
    return (rgb.detach().clamp(0, 1).permute(0, 2, 3, 1).cpu().numpy() * 255.0 + 0.5).astype(np.uint8)


@torch.no_grad()
def write_run_outputs(cfg: RunConfig, c: Components, out: Path, hq_scale: int = 0) -> RunOutputs:
    """Render the final motion and write frames, videos, vector files, previews and data.

    Parameters
    ----------
    cfg : RunConfig
        The run's config (fps, size).
    c : Components
        Trained components.
    out : Path
        Run folder.
    hq_scale : int
        If > 0 (and the clipart is vector), also write ``animation_hq.mp4`` rasterised
        from the vector frames by resvg at ``hq_scale × size`` pixels.
    """
    out = Path(out)
    motion = c.motion()
    export_cfg = dataclasses.replace(cfg.render, supersample=cfg.export_supersample)
    renderer = MeshRenderer.from_clipart(c.clipart, c.mesh, export_cfg).to(c.device)
    frames = to_uint8(renderer(motion.vertices).rgb)
    vertices = motion.vertices.detach().to("cpu", torch.float64).numpy()
    keypoints = motion.keypoints.detach().to("cpu", torch.float64).numpy()
    mesh, clipart = c.mesh, c.clipart

    write_png_frames(frames, inside(out, "frames"))
    gif = write_gif(frames, inside(out, "animation.gif"), cfg.fps)
    mp4 = write_mp4(frames, inside(out, "animation.mp4"), cfg.fps)
    svg_path: Path | None = None
    if clipart.shapes:
        svg_frames = write_svg_frames(clipart.shapes, mesh, vertices, cfg.size, inside(out, "frames"),
                                      source=clipart.source)
        svg_path = write_animated_svg(clipart.shapes, mesh, vertices, cfg.size, cfg.fps, inside(out, "animation.svg"),
                                      source=clipart.source)
        if hq_scale > 0:
            hq = rasterize_svg_frames(svg_frames, scale=hq_scale)
            write_mp4(hq, inside(out, "animation_hq.mp4"), cfg.fps)
    rest = (composite_over_white(clipart.texture) * 255 + 0.5).astype(np.uint8)
    from PIL import Image

    atomic_write(inside(out, "rest.png"), lambda p: Image.fromarray(rest).resize(
        (cfg.size, cfg.size), Image.LANCZOS).save(p, format="PNG"))
    sheet = contact_sheet(frames, inside(out, "contact_sheet.png"))
    trajectory_plot(frames[0], keypoints, inside(out, "trajectories.png"), edges=clipart.rig.edges)
    traj = inside(out, "trajectories.json")
    atomic_write_text(traj, json.dumps({"fps": cfg.fps, "size": [cfg.size, cfg.size],
                                        "keypoints": np.round(keypoints, 4).tolist()}))
    atomic_write(inside(out, "meshes.npz"), lambda p: np.savez_compressed(
        p, vertices=vertices, faces=mesh.faces, rest=mesh.vertices))
    atomic_write(inside(out, "mesh.npz"), lambda p: save_mesh_npz(mesh, p))
    atomic_write(inside(out, "rig.json"), lambda p: save_rig_json(clipart.rig, p, clipart.size))
    return RunOutputs(Path(gif), Path(mp4), svg_path, Path(sheet), traj)
