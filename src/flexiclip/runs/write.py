"""Writing a run folder from the final motion (names in :mod:`flexiclip.runs.layout`).

``write_exports`` (the animation files) is shared with ``flexiclip export``, which
rebuilds them from a finished run; :func:`write_run_folder` writes everything at
the end of ``flexiclip animate``. The settings they read are a
:class:`RunSettings` (a :class:`~flexiclip.train.config.RunConfig` is one).
"""

from __future__ import annotations

import dataclasses
import json
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch

from flexiclip.clipart.clipart import Clipart
from flexiclip.export.svg.animated import write_animated_svg
from flexiclip.export.lottie.document import write_lottie

from flexiclip.export.background import composite, parse_background
from flexiclip.export.previews import contact_sheet, rest_picture, trajectory_plot
from flexiclip.export.raster import (PNG_COMPRESS_LEVEL, rasterize_svg_frames, write_gif, write_mp4,
                                     write_png_frames)
from flexiclip.export.svg.frames import frame_svg_strings, write_frame_texts, write_svg_frames
from flexiclip.export.svg.rasterize import rasterize_frame_texts
from flexiclip.export.webp import write_webp
from flexiclip.helper_process import HelperJob, HelperLost, HelperProcess
from flexiclip.io_utils import atomic_write, atomic_write_text, inside, run_concurrently
from flexiclip.mesh.mesh import Mesh
from flexiclip.mesh.mesh_io import save_mesh_npz
from flexiclip.render.mesh_renderer import MeshRenderer
from flexiclip.render.render_config import RenderConfig
from flexiclip.rig.rig_json import save_rig_json
from flexiclip.runs.helper_share import SHARED_KINDS, write_frames_gif_webp
from flexiclip.runs.layout import (ANIMATION_FILES, CONTACT_SHEET, FRAMES, MESH, MESHES, REST, RIG, TRAJECTORIES,
                                   TRAJECTORY_PLOT)

log = logging.getLogger(__name__)

#: The previews' background (and the MP4's, unless ``--background`` gives another colour).
WHITE = (255, 255, 255)


class RunSettings(Protocol):
    """What the writers read of a run's config (:class:`~flexiclip.train.config.RunConfig` has it)."""

    size: int
    fps: int
    render: RenderConfig
    export_supersample: int
    background: str


@dataclass
class RunOutputs:
    """Paths of the main outputs."""

    gif: Path
    mp4: Path
    svg: Path | None
    contact_sheet: Path
    trajectories: Path
    lottie: Path | None = None
    hq: Path | None = None
    webp: Path | None = None


def to_uint8(rgb: torch.Tensor) -> np.ndarray:
    """``(N, C, H, W)`` float in [0, 1] → ``(N, H, W, C)`` uint8."""
    scaled: np.ndarray = rgb.detach().clamp(0, 1).permute(0, 2, 3, 1).cpu().numpy() * 255.0 + 0.5
    return scaled.astype(np.uint8)


#: What ``flexiclip export`` can rebuild (``write_exports``'s ``kinds``).
EXPORT_KINDS = ("lottie", "svg", "gif", "mp4", "webp")
#: The kinds drawn from the raster frames (they also write ``frames/*.png``).
RASTER_KINDS = frozenset({"gif", "mp4", "webp"})


@torch.no_grad()
def export_frame_texts(clipart: Clipart, mesh: Mesh, vertices: torch.Tensor | np.ndarray,
                       size: int) -> list[str] | None:
    """The documents of the vector frames ``frames/frame_*.svg`` of ``(N, V, 2)`` vertices, which the
    raster frames are pictures of; ``None`` for a raster clipart (it has no vector frames)."""
    if not (clipart.shapes and clipart.source is not None):
        return None
    v = vertices.detach().to("cpu", torch.float64).numpy() if isinstance(vertices, torch.Tensor) else vertices
    return frame_svg_strings(clipart.shapes, mesh, np.asarray(v, dtype=np.float64), size, source=clipart.source)


def render_export_frames(cfg: RunSettings, clipart: Clipart, mesh: Mesh, vertices: torch.Tensor,
                         texts: Sequence[str] | None = None) -> np.ndarray:
    """The exported raster frames ``(N, size, size, 4)`` uint8 RGBA (straight alpha, transparent
    where nothing is drawn) of ``(N, V, 2)`` vertices.

    A vector clipart's frames are resvg's pictures of its vector frames
    (:mod:`flexiclip.export.svg.rasterize`: one picture, one paint order, in every output;
    ``texts``: those frames' documents from :func:`export_frame_texts`, made here when not
    given); a raster clipart's come from the mesh renderer at ``export_supersample``.
    """
    if clipart.shapes and clipart.source is not None:
        if texts is None:
            texts = export_frame_texts(clipart, mesh, vertices, cfg.size)
        assert texts is not None
        return rasterize_frame_texts(texts, cfg.size)
    export_cfg = dataclasses.replace(cfg.render, supersample=cfg.export_supersample, background=(0.0, 0.0, 0.0))
    renderer = MeshRenderer.from_clipart(clipart, mesh, export_cfg).to(vertices.device)
    out = renderer(vertices)  # over black: rgb is the premultiplied colour
    alpha = out.alpha.clamp(0, 1)
    # fully transparent pixels carry white: a reader that drops alpha (convert("RGB")) still sees white
    straight = torch.where(alpha > 0, out.rgb / alpha.clamp_min(1e-12), torch.ones_like(out.rgb))
    return to_uint8(torch.cat((straight.clamp(0, 1), alpha), dim=1))


def write_exports(cfg: RunSettings, clipart: Clipart, mesh: Mesh, vertices: np.ndarray, frames: np.ndarray | None,
                  out: Path, kinds: Sequence[str] = EXPORT_KINDS, hq_scale: int = 0,
                  frame_texts: Sequence[str] | None = None) -> dict[str, Path]:
    """Write the animation files of ``kinds`` into the run folder ``out``.

    ``gif``/``mp4``/``webp`` need the raster ``frames`` (``(N, H, W, 4)`` RGBA uint8) and also
    write ``frames/frame_*.png`` (RGBA); the GIF and MP4 take ``cfg.background``;
    ``svg`` writes ``frames/frame_*.svg`` and ``animation.svg``
    (and ``animation_hq.mp4`` when ``hq_scale > 0``); ``lottie`` writes ``animation.json``.
    ``frame_texts`` are the frame SVGs' documents when already made
    (:func:`export_frame_texts` of these vertices). Vector kinds are skipped for raster
    cliparts. Every file is written atomically.

    Returns
    -------
    dict
        Output name (``gif``, ``mp4``, ``svg``, ``lottie``, ``hq``) → path written.
    """
    unknown = set(kinds) - set(EXPORT_KINDS)
    if unknown:
        raise ValueError(f"unknown export kinds {sorted(unknown)}; choose from {EXPORT_KINDS}")
    if RASTER_KINDS & set(kinds) and frames is None:
        raise ValueError("gif/mp4/webp exports need the rendered frames")
    # side by side in threads: for `flexiclip export` that took 0.94 s against 1.14 s one after another
    # (benchmarks/speed/writers.py); write_run_folder, with its previews too, is faster in turn
    vectors, *rasters = run_concurrently(
        lambda: write_vector_exports(cfg, clipart, mesh, vertices, out, kinds, hq_scale, frame_texts),
        *raster_writers(cfg, frames, out, kinds).values())
    return {**dict(r for r in rasters if r is not None), **vectors}


def raster_writers(cfg: RunSettings, frames: np.ndarray | None, out: Path,
                   kinds: Sequence[str]) -> dict[str, Callable[[], tuple[str, Path] | None]]:
    """The writers of the raster ``kinds`` of :func:`write_exports`, by kind: ``"frames"`` (the PNG
    frames; returns ``None``) and one per animation file (returns ``(kind, path)``)."""
    if frames is None or not RASTER_KINDS & set(kinds):
        return {}
    background = getattr(cfg, "background", None)
    clip = frames
    encoders: dict[str, Callable[[Path], Path]] = {
        "gif": lambda p: write_gif(clip, p, cfg.fps, background),
        "mp4": lambda p: write_mp4(clip, p, cfg.fps, background=background),
        "webp": lambda p: write_webp(clip, p, cfg.fps)}

    def png_frames() -> None:
        write_png_frames(clip, inside(out, FRAMES))

    def encoder(kind: str) -> Callable[[], tuple[str, Path]]:
        return lambda: (kind, encoders[kind](inside(out, ANIMATION_FILES[kind])))

    return {"frames": png_frames, **{kind: encoder(kind) for kind in encoders if kind in kinds}}


def write_vector_exports(cfg: RunSettings, clipart: Clipart, mesh: Mesh, vertices: np.ndarray, out: Path,
                         kinds: Sequence[str] = EXPORT_KINDS, hq_scale: int = 0,
                         frame_texts: Sequence[str] | None = None) -> dict[str, Path]:
    """The vector ``kinds`` of :func:`write_exports` (``svg``, ``hq``, ``lottie``); nothing for a raster clipart."""
    written: dict[str, Path] = {}
    if not clipart.shapes:
        return written
    if "svg" in kinds:
        if frame_texts is not None and clipart.source is not None:
            svg_frames = write_frame_texts(frame_texts, inside(out, FRAMES))
        else:
            svg_frames = write_svg_frames(clipart.shapes, mesh, vertices, cfg.size, inside(out, FRAMES),
                                          source=clipart.source)
        written["svg"] = write_animated_svg(clipart.shapes, mesh, vertices, cfg.size, cfg.fps,
                                            inside(out, ANIMATION_FILES["svg"]), source=clipart.source)
        if hq_scale > 0:
            hq = rasterize_svg_frames(svg_frames, scale=hq_scale)
            written["hq"] = Path(write_mp4(hq, inside(out, ANIMATION_FILES["hq"]), cfg.fps))
    if "lottie" in kinds:
        written["lottie"] = write_lottie(clipart.shapes, mesh, vertices, cfg.size, cfg.fps,
                                         inside(out, ANIMATION_FILES["lottie"]), name=clipart.name,
                                         source=clipart.source)
    return written


@torch.no_grad()
def write_run_folder(cfg: RunSettings, clipart: Clipart, mesh: Mesh, vertices: torch.Tensor, keypoints: np.ndarray,
                     out: Path, hq_scale: int = 0, helper: HelperProcess | None = None) -> RunOutputs:
    """Render the final motion and write frames, videos, vector files, previews and data.

    Parameters
    ----------
    cfg : RunSettings
        The run's settings (fps, size, renderer).
    clipart, mesh : Clipart, Mesh
        The run's clipart and rest mesh.
    vertices : torch.Tensor
        ``(N, V, 2)`` the final meshes' vertices (canvas px).
    keypoints : np.ndarray
        ``(N, M, 2)`` the keypoint trajectories.
    out : Path
        Run folder.
    hq_scale : int
        If > 0 (and the clipart is vector), also write ``animation_hq.mp4`` rasterised
        from the vector frames by resvg at ``hq_scale × size`` pixels.
    helper : HelperProcess, optional
        A second process (:mod:`flexiclip.helper_process`): it draws the first half of a
        vector clipart's frames while this one draws the rest, then writes the PNG frames,
        the GIF and the WebP while this one writes the rest (the same files). Without it (or
        when it is lost) all is written here, one writer after another.
    """
    out = Path(out)
    verts = vertices.to("cpu", torch.float64).numpy()
    texts = export_frame_texts(clipart, mesh, verts, cfg.size)  # made once: the SVG frames and their pictures
    if helper is not None:
        frames = _frames_beside(helper, cfg, clipart, mesh, vertices, texts)
        background = getattr(cfg, "background", None)
        share = _submit_or_none(helper, write_frames_gif_webp, frames, out, cfg.fps, background)
        log.info("the helper process (pid %d) writes %s", helper.pid,
                 "the PNG frames, GIF and WebP" if share is not None else "nothing: it ended")
        try:  # the MP4, vector files, previews and data here, as the helper writes its share
            written = _write_rest(cfg, clipart, mesh, verts, texts, frames, keypoints, out, hq_scale,
                                  kinds=tuple(k for k in EXPORT_KINDS if k not in SHARED_KINDS))
        finally:
            shared = _share_result(share, frames, out, cfg.fps, background)
        return _outputs({**written, **shared}, out)
    # one after another: these writers hold the GIL, and side by side in threads with the previews
    # (or in forked children) they took longer (benchmarks/README.md, "Twelfth round")
    frames = render_export_frames(cfg, clipart, mesh, vertices, texts)
    return _outputs(_write_rest(cfg, clipart, mesh, verts, texts, frames, keypoints, out, hq_scale), out)


def _frames_beside(helper: HelperProcess, cfg: RunSettings, clipart: Clipart, mesh: Mesh, vertices: torch.Tensor,
                   texts: Sequence[str] | None) -> np.ndarray:
    """The export frames, the helper drawing the first half of a vector clipart's (:func:`render_export_frames`)."""
    half = len(texts) // 2 if texts is not None else 0
    drawn = None
    if texts is not None and half:
        drawn = _submit_or_none(helper, rasterize_frame_texts, texts[:half], cfg.size)
    mine = render_export_frames(cfg, clipart, mesh, vertices[half:], None if texts is None else texts[half:])
    if not half:
        return mine
    first = None
    if drawn is not None:
        try:
            first = drawn.result()
        except HelperLost:
            pass
    if first is None:
        assert texts is not None
        first = rasterize_frame_texts(texts[:half], cfg.size)
    return np.concatenate([first, mine])


def _submit_or_none(helper: HelperProcess, fn: Callable[..., Any], *args: Any) -> HelperJob | None:
    try:
        return helper.submit(fn, *args)
    except HelperLost:
        return None


def _share_result(share: HelperJob | None, frames: np.ndarray, out: Path, fps: float,
                  background: str | None) -> dict[str, Path]:
    """The helper's share of the writers once written (here, when the helper was lost)."""
    if share is not None:
        try:
            result: dict[str, Path] = share.result()
            return result
        except HelperLost:
            log.info("the helper process ended: writing its share of the outputs here")
    return write_frames_gif_webp(frames, out, fps, background)


def _outputs(written: dict[str, Path], out: Path) -> RunOutputs:
    return RunOutputs(written["gif"], written["mp4"], written.get("svg"), Path(written["contact_sheet"]),
                      inside(out, TRAJECTORIES), written.get("lottie"), written.get("hq"), written.get("webp"))


def _write_rest(cfg: RunSettings, clipart: Clipart, mesh: Mesh, verts: np.ndarray, texts: Sequence[str] | None,
                frames: np.ndarray, keypoints: np.ndarray, out: Path, hq_scale: int,
                kinds: Sequence[str] = EXPORT_KINDS) -> dict[str, Path]:
    """The files of :func:`write_run_folder` but for the helper's share: the vector files, the
    raster ``kinds`` (and, with all of them, the PNG frames), the previews, the data files.

    The MP4 is fed to ffmpeg from a thread from the start; the rest is written one after
    another meanwhile (they hold the GIL), the encoders in between the vector files and the previews.
    """
    from PIL import Image

    writers = raster_writers(cfg, frames, out, kinds)
    if not set(RASTER_KINDS) <= set(kinds):
        writers.pop("frames", None)
    shown = composite(frames, WHITE)  # the previews, on white
    background = getattr(cfg, "background", None)
    if "mp4" in writers and parse_background(background).colour == WHITE:  # its frames are these
        writers["mp4"] = lambda: ("mp4", write_mp4(shown, inside(out, ANIMATION_FILES["mp4"]), cfg.fps,
                                                   background=background))
    fed = [writers.pop("mp4")] if "mp4" in writers else []

    def in_turn() -> dict[str, Path]:
        vectors = write_vector_exports(cfg, clipart, mesh, verts, out, hq_scale=hq_scale, frame_texts=texts)
        written = dict(r for r in (write() for write in writers.values()) if r is not None)
        written["contact_sheet"] = contact_sheet(shown, inside(out, CONTACT_SHEET))
        trajectory_plot(shown[0], keypoints, inside(out, TRAJECTORY_PLOT), edges=clipart.rig.edges)
        rest = Image.fromarray(rest_picture(clipart.texture, cfg.size))
        atomic_write(inside(out, REST), lambda p: rest.save(p, format="PNG", compress_level=PNG_COMPRESS_LEVEL))
        atomic_write_text(inside(out, TRAJECTORIES), json.dumps({"fps": cfg.fps, "size": [cfg.size, cfg.size],
                                                                 "keypoints": np.round(keypoints, 4).tolist()}))
        atomic_write(inside(out, MESHES), lambda p: np.savez_compressed(
            p, vertices=verts, faces=mesh.faces, rest=mesh.vertices))
        atomic_write(inside(out, MESH), lambda p: save_mesh_npz(mesh, p))
        atomic_write(inside(out, RIG), lambda p: save_rig_json(clipart.rig, p, clipart.size))
        return {**written, **vectors}

    done, *mp4 = run_concurrently(in_turn, *fed)
    return {**done, **dict(r for r in mp4 if r is not None)}
