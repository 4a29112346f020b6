"""Sprite sheets for game engines: one PNG atlas, a TexturePacker JSON (hash) and a Godot 4 SpriteFrames.

The atlas holds the ``N`` RGBA frames on a grid of ``ceil(√N)`` columns, each
``W × H`` cell ``PADDING`` transparent pixels from the next (no bleeding under
filtering). ``NAME.json`` is TexturePacker's *JSON (Hash)* layout, which Phaser
(``this.load.atlas``) and PixiJS (``Assets.load`` → ``Spritesheet``, with its
``animations``) read; every frame carries its ``duration`` in ms. ``NAME.tres`` is a
Godot 4 ``SpriteFrames`` resource with one looping animation ``default`` at the clip's
fps, its frames ``AtlasTexture`` regions of ``res://NAME.png`` (put both files at the
project root, or change the path).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from flexiclip.export.background import to_rgba_frames
from flexiclip.export.raster import gif_durations_ms
from flexiclip.io_utils import atomic_write, atomic_write_text

__all__ = ["PADDING", "SpriteSheet", "atlas_layout", "write_spritesheet"]

#: Transparent pixels between neighbouring cells (and none around the atlas).
PADDING = 2


@dataclass(frozen=True)
class SpriteSheet:
    """The three files of a sprite sheet."""

    atlas: Path
    json: Path
    godot: Path


def atlas_layout(n: int, width: int, height: int, padding: int = PADDING) -> tuple[list[tuple[int, int]], int, int]:
    """Top-left corners of ``n`` cells of ``width × height`` px and the atlas size.

    Returns
    -------
    corners : list of (int, int)
        ``(x, y)`` of frame ``k``'s cell, row by row.
    atlas_w, atlas_h : int
        Atlas size in px.
    """
    cols = max(1, math.ceil(math.sqrt(n)))
    rows = max(1, math.ceil(n / cols))
    corners = [((k % cols) * (width + padding), (k // cols) * (height + padding)) for k in range(n)]
    return corners, cols * width + (cols - 1) * padding, rows * height + (rows - 1) * padding


def _godot_tres(image: str, corners: list[tuple[int, int]], w: int, h: int, fps: float) -> str:
    lines = [f'[gd_resource type="SpriteFrames" load_steps={len(corners) + 2} format=3]', "",
             f'[ext_resource type="Texture2D" path="res://{image}" id="1_atlas"]', ""]
    for k, (x, y) in enumerate(corners):
        lines += [f'[sub_resource type="AtlasTexture" id="AtlasTexture_{k}"]', 'atlas = ExtResource("1_atlas")',
                  f"region = Rect2({x}, {y}, {w}, {h})", ""]
    frames = ", ".join(f'{{\n"duration": 1.0,\n"texture": SubResource("AtlasTexture_{k}")\n}}'
                       for k in range(len(corners)))
    lines += ["[resource]", f'animations = [{{\n"frames": [{frames}],\n"loop": true,\n"name": &"default",\n'
              f'"speed": {float(fps)!r}\n}}]', ""]
    return "\n".join(lines)


def write_spritesheet(frames: np.ndarray, folder: Path, fps: float, name: str = "animation_sheet") -> SpriteSheet:
    """Write ``NAME.png`` (atlas), ``NAME.json`` (TexturePacker hash) and ``NAME.tres`` (Godot 4) into ``folder``.

    Parameters
    ----------
    frames : np.ndarray
        ``(N, H, W, 4)`` straight-alpha RGBA (or RGB) uint8 frames.
    folder : Path
        Output folder (exists).
    fps : float
        Playback rate (the JSON's per-frame ``duration``, Godot's ``speed``).
    name : str
        Base name of the three files.

    Returns
    -------
    SpriteSheet
        The paths written.
    """
    f = to_rgba_frames(frames)
    n, h, w = f.shape[:3]
    corners, aw, ah = atlas_layout(n, w, h)
    atlas = np.zeros((ah, aw, 4), np.uint8)
    for (x, y), frame in zip(corners, f):
        atlas[y:y + h, x:x + w] = frame
    folder = Path(folder)
    png, js, tres = folder / f"{name}.png", folder / f"{name}.json", folder / f"{name}.tres"
    atomic_write(png, lambda p: Image.fromarray(atlas, "RGBA").save(p, format="PNG"))
    names = [f"frame_{k:03d}" for k in range(n)]
    durations = gif_durations_ms(n, fps)
    doc = {"frames": {nm: {"frame": {"x": x, "y": y, "w": w, "h": h}, "rotated": False, "trimmed": False,
                           "spriteSourceSize": {"x": 0, "y": 0, "w": w, "h": h}, "sourceSize": {"w": w, "h": h},
                           "duration": d}
                      for nm, (x, y), d in zip(names, corners, durations)},
           "animations": {"default": names},
           "meta": {"app": "flexiclip", "version": "1", "image": png.name, "format": "RGBA8888",
                    "size": {"w": aw, "h": ah}, "scale": "1", "frameRate": float(fps),
                    "frameTags": [{"name": "default", "from": 0, "to": n - 1, "direction": "forward"}]}}
    atomic_write_text(js, json.dumps(doc, indent=1) + "\n")
    atomic_write_text(tres, _godot_tres(png.name, corners, w, h, fps))
    return SpriteSheet(png, js, tres)
