"""The animated SVG plays in a real browser: headless Chromium at chosen animation times."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flexiclip.svg.document import parse_svg_shapes
from flexiclip.svg.resvg_render import render_svg_string
from flexiclip.export.svg.animated import write_animated_svg
from flexiclip.export.svg.frames import frame_svg_string
from flexiclip.mesh.mesh import Mesh

from tests._support.browser import chromium, screenshot
from tests._support.meshes import canvas_mesh

pytestmark = pytest.mark.browser

SIZE = 160
FPS = 8.0
N = 8
SVG = f"""<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {SIZE} {SIZE}">
<rect x="30" y="30" width="60" height="40" fill="#c03020"/>
<circle cx="100" cy="110" r="25" fill="#2050d0" stroke="#000" stroke-width="3"/>
</svg>"""


def scene() -> tuple[list, Mesh, np.ndarray]:
    shapes = parse_svg_shapes(SVG.encode(), SIZE)
    mesh = canvas_mesh(shapes, SIZE, "qa200")
    k = np.arange(N)[:, None, None]
    vertices = mesh.vertices[None] + np.concatenate([4.0 * k, 2.5 * k], axis=-1)  # 4 px right, 2.5 px down per frame
    return shapes, mesh, vertices


def test_animated_svg_plays_in_chromium(tmp_path: Path) -> None:
    exe = chromium()
    if exe is None:
        pytest.skip("no chromium / chromium-browser binary on PATH")
    shapes, mesh, vertices = scene()
    path = write_animated_svg(shapes, mesh, vertices, SIZE, FPS, tmp_path / "animation.svg")
    svg = path.read_text(encoding="utf-8")

    early = (1 + 0.5) / FPS  # middle of frame 1
    late = (5 + 0.5) / FPS  # middle of frame 5
    a = screenshot(exe, svg, early, tmp_path, "a", SIZE)
    b = screenshot(exe, svg, late, tmp_path, "b", SIZE)
    a2 = screenshot(exe, svg, early, tmp_path, "a2", SIZE)
    assert np.abs(a - a2).max() < 1e-9  # same time, same picture
    assert np.abs(a - b).mean() > 5.0 / 255  # different times, different pictures

    # The browser shows the frame due at that time (it plays at the run's fps).
    for shot, k in ((a, 1), (b, 5)):
        rgba = render_svg_string(frame_svg_string(shapes, mesh, vertices[k], SIZE), SIZE, SIZE)
        ref = rgba[..., :3] + 1.0 - rgba[..., 3:]
        errors = []
        for j in range(N):
            other = render_svg_string(frame_svg_string(shapes, mesh, vertices[j], SIZE), SIZE, SIZE)
            errors.append(np.abs(shot - (other[..., :3] + 1.0 - other[..., 3:])).mean())
        assert int(np.argmin(errors)) == k
        assert np.abs(shot - ref).mean() < 2.0 / 255

    # One loop lasts N / fps seconds: time t and t + N / fps show the same frame.
    wrapped = screenshot(exe, svg, early + N / FPS, tmp_path, "wrapped", SIZE)
    assert np.abs(wrapped - a).mean() < 0.5 / 255
