"""The clipart as the page shows it: rig preview (``prepare``'s ``mesh.png``) and
the posed preview (ARAP of one key pose, rendered by the run's renderer).

Both images are ``PREVIEW_SCALE`` times the editing canvas, so a click at image pixel
``(u, v)`` is canvas point ``(u, v) / PREVIEW_SCALE``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from PIL import Image, ImageDraw, ImageFont

from flexiclip.clipart.clipart import Clipart
from flexiclip.clipart.load import load
from flexiclip.deform.arap import ARAPDeformer
from flexiclip.export.previews import write_mesh_preview
from flexiclip.io_utils import atomic_write
from flexiclip.mesh.build_mesh import build_mesh
from flexiclip.mesh.mesh import Mesh
from flexiclip.render.mesh_renderer import MeshRenderer
from flexiclip.render.render_config import RenderConfig
from flexiclip.rig.body import Body
from flexiclip.rig.body_labels import body_of, label_rig
from flexiclip.rig.label_positions import part_label_positions
from flexiclip.rig.rig import Rig

#: Canvas side (px) of the editing view; key poses and the edited rig refer to it.
EDIT_SIZE = 256
#: Preview image pixels per canvas pixel.
PREVIEW_SCALE = 2


class ClipartView:
    """A loaded, meshed clipart with its (possibly edited) rig, and its previews.

    Parameters
    ----------
    path : Path
        Clipart file (SVG, PNG, WebP, JPEG).
    rig : Rig or Path, optional
        Edited rig (canvas px of ``size``) or a rig.json; else the rig beside the file, else automatic.
    rig_files : dict, optional
        AniClipart rig files ``{"keypoints": SVG, "skeleton": TXT, "layers": JSON}`` (any subset).
    auto_rig : bool
        Ignore rig files beside ``path``.
    size : int
        Canvas side.
    max_svg_bytes : int
        SVG size limit (as ``--max-svg-mb``).
    """

    def __init__(self, path: Path, rig: Rig | Path | None = None, auto_rig: bool = False, size: int = EDIT_SIZE,
                 max_svg_bytes: int = 20_000_000, rig_files: dict[str, Path] | None = None) -> None:
        self.path = Path(path)
        self.size = int(size)
        files = rig_files or {}
        self.clipart: Clipart = load(self.path, size=self.size, rig=rig, auto_rig_only=auto_rig and rig is None,
                                     max_svg_bytes=max_svg_bytes, keypoints=files.get("keypoints"),
                                     skeleton=files.get("skeleton"), layers=files.get("layers"))
        self.mesh: Mesh = build_mesh(self.clipart)
        self._arap: ARAPDeformer | None = None
        self._renderer: MeshRenderer | None = None

    @property
    def rig(self) -> Rig:
        return self.clipart.rig

    def summary(self) -> str:
        """``name: M keypoints (source rig), F faces, V vertices`` (as ``flexiclip prepare`` prints)."""
        c, m = self.clipart, self.mesh
        return (f"{c.name}: {c.rig.num_keypoints} keypoints ({c.rig.source} rig), {m.num_faces} faces, "
                f"{m.num_vertices} vertices")

    @property
    def body(self) -> Body:
        """The rig's body-part labels (:func:`~flexiclip.rig.body_labels.body_of`: stored, template or inferred)."""
        return body_of(self.rig, mask=self.clipart.alpha > 0.5, size=self.size)

    def relabel(self, body: Body) -> None:
        """Store ``body``'s labels in the rig (the run's ``rig.json`` then carries them)."""
        self.clipart.rig = label_rig(self.rig, body)

    def rig_preview(self, path: Path) -> Path:
        """``prepare``'s mesh preview: mesh, skeleton, numbered keypoints and the part labels."""
        labels = part_label_positions(self.rig.keypoints, self.body)
        return write_mesh_preview(self.clipart, self.mesh, Path(path), scale=PREVIEW_SCALE, labels=labels)

    @torch.no_grad()
    def posed_image(self, pose: np.ndarray) -> np.ndarray:
        """``(S, S, 3)`` uint8 render of the clipart ARAP-deformed to keypoints ``pose`` ``(M, 2)``."""
        if self._arap is None or self._renderer is None:  # (built together, on first use)
            self._arap = ARAPDeformer(self.mesh)
            self._renderer = MeshRenderer.from_clipart(self.clipart, self.mesh, RenderConfig(size=self.size))
        verts = self._arap(torch.as_tensor(np.asarray(pose)[None], dtype=torch.float32))
        rgb = self._renderer(verts).rgb[0]  # (3, S, S)
        return (rgb.clamp(0, 1).permute(1, 2, 0).numpy() * 255 + 0.5).astype(np.uint8)

    def pose_preview(self, pose: np.ndarray, path: Path, selected: int | None = None,
                     moved: set[int] | frozenset[int] = frozenset(), onions: tuple[np.ndarray, ...] = ()) -> Path:
        """Posed render with the skeleton, numbered keypoints (moved ones in blue, the picked one
        ringed) and faint rest positions, ``PREVIEW_SCALE`` times the canvas; ``onions`` are
        ``(M, 2)`` poses drawn as faint skeletons under it (the timeline's previous and next keys:
        the first in green, the second in purple)."""
        s = PREVIEW_SCALE
        img = Image.fromarray(self.posed_image(pose)).resize((self.size * s, self.size * s), Image.Resampling.BILINEAR)
        draw = ImageDraw.Draw(img)
        font = ImageFont.load_default(size=8 * s)
        kp = np.asarray(pose, dtype=np.float64) * s
        rest = np.asarray(self.rig.keypoints, dtype=np.float64) * s
        edges = np.asarray(self.rig.edges, dtype=np.int64).reshape(-1, 2)
        for onion, colour in zip(onions, ((120, 200, 120), (190, 140, 220))):
            ok = np.asarray(onion, dtype=np.float64) * s
            for i, j in edges:
                draw.line([tuple(ok[i]), tuple(ok[j])], fill=colour, width=2)
            for x, y in ok:
                draw.ellipse([x - 3, y - 3, x + 3, y + 3], outline=colour, width=1)
        for i in moved:
            draw.line([tuple(rest[i]), tuple(kp[i])], fill=(150, 150, 150), width=1)
            draw.ellipse([rest[i][0] - 3, rest[i][1] - 3, rest[i][0] + 3, rest[i][1] + 3], outline=(150, 150, 150))
        for i, j in edges:
            draw.line([tuple(kp[i]), tuple(kp[j])], fill=(255, 153, 0), width=4)
        for i, (x, y) in enumerate(kp):
            colour = (30, 100, 230) if i in moved else (230, 25, 75)
            draw.ellipse([x - 6, y - 6, x + 6, y + 6], fill=colour, outline=(255, 255, 255), width=2)
            if i == selected:
                draw.ellipse([x - 12, y - 12, x + 12, y + 12], outline=(0, 170, 0), width=3)
            draw.text((x + 7, y - 8 * s - 2), str(i), fill=(0, 0, 0), font=font, stroke_width=2,
                      stroke_fill=(255, 255, 255))
        return atomic_write(Path(path), lambda p: img.save(p, format="PNG"))
