"""The paint-keeping animated SVG plays in Chromium: moved gradients, clip paths and masks follow their parts."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from flexiclip.clipart.load import load
from flexiclip.svg.resvg_render import render_svg_string
from flexiclip.export.svg.animated import write_animated_svg
from flexiclip.export.svg.frames import frame_svg_string
from flexiclip.mesh.build_mesh import build_mesh

from tests._support.cliparts import PAINT
from tests._support.browser import chromium, screenshot

pytestmark = pytest.mark.browser
SIZE, FPS, N = 160, 6.0, 6


def over_white(rgba: np.ndarray) -> np.ndarray:
    return rgba[..., :3] + 1.0 - rgba[..., 3:]


@pytest.mark.parametrize("name", ["clip_mask_badge.svg", "octopus_gradient.svg"])
def test_moved_paint_plays_in_chromium(name: str, tmp_path: Path) -> None:
    exe = chromium()
    if exe is None:
        pytest.skip("no chromium / chromium-browser binary on PATH")
    clip = load(PAINT / name, size=SIZE, supersample=1)
    mesh = build_mesh(clip)
    frames = []
    for k in range(N):  # a growing rotation about the centre plus a drift
        a = math.radians(7.0 * k)
        r = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        c = np.array([SIZE / 2, SIZE / 2])
        frames.append((mesh.vertices - c) @ r.T + c + np.array([1.5 * k, -k]))
    vertices = np.stack(frames)
    svg = write_animated_svg(clip.shapes, mesh, vertices, SIZE, FPS, tmp_path / "animation.svg",
                             source=clip.source).read_text(encoding="utf-8")
    assert "animateTransform" in svg
    refs = [over_white(render_svg_string(frame_svg_string(clip.shapes, mesh, v, SIZE, source=clip.source),
                                         SIZE, SIZE)) for v in vertices]
    for k in (1, 4):
        shot = screenshot(exe, svg, (k + 0.5) / FPS, tmp_path, f"f{k}", SIZE)
        errors = [float(np.abs(shot - ref).mean()) for ref in refs]
        assert int(np.argmin(errors)) == k, errors
        assert errors[k] < 2.0 / 255, f"{name} frame {k}: browser vs resvg {errors[k] * 255:.2f}/255"
