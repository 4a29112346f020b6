"""The animated SVG plays in a real browser: headless Chromium at chosen animation times."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import triangle
from PIL import Image

from flexiclip.clipart.svg_shapes import parse_svg_shapes
from flexiclip.clipart.svg_texture import render_svg_string
from flexiclip.export.animated_svg import write_animated_svg
from flexiclip.export.svg_frames import frame_svg_string
from flexiclip.mesh.barycentric_binding import barycentric_binding
from flexiclip.mesh.mesh import Mesh

pytestmark = pytest.mark.browser

SIZE = 160
FPS = 8.0
N = 8
SVG = f"""<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {SIZE} {SIZE}">
<rect x="30" y="30" width="60" height="40" fill="#c03020"/>
<circle cx="100" cy="110" r="25" fill="#2050d0" stroke="#000" stroke-width="3"/>
</svg>"""


def chromium() -> str | None:
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return None


def scene() -> tuple[list, Mesh, np.ndarray]:
    shapes = parse_svg_shapes(SVG.encode(), SIZE)
    box = np.array([[0, 0], [SIZE, 0], [SIZE, SIZE], [0, SIZE]], dtype=np.float64)
    t = triangle.triangulate({"vertices": box}, "qa200")
    v, f = t["vertices"], t["triangles"].astype(np.int64)
    face, bary = barycentric_binding(np.concatenate([s.points for s in shapes]), v, f)
    z = np.zeros(0, np.int64)
    mesh = Mesh(v, f, z, z, z, np.zeros((0, 2)), np.zeros(len(f), np.int64), point_face=face, point_bary=bary)
    k = np.arange(N)[:, None, None]
    vertices = v[None] + np.concatenate([4.0 * k, 2.5 * k], axis=-1)  # 4 px right, 2.5 px down per frame
    return shapes, mesh, vertices


def screenshot(exe: str, svg: str, t: float, work: Path, tag: str) -> np.ndarray:
    """Chromium's picture of ``svg`` inlined in a page, paused at animation time ``t`` seconds."""
    page = work / f"page_{tag}.html"
    page.write_text(
        "<!DOCTYPE html><html><head><meta charset='utf-8'><style>html,body{margin:0;padding:0;"
        "background:#fff;overflow:hidden}svg{display:block}</style></head><body>"
        f"{svg}<script>const s=document.querySelector('svg');s.pauseAnimations();s.setCurrentTime({t});"
        "</script></body></html>",
        encoding="utf-8",
    )
    shot = work / f"shot_{tag}.png"
    cmd = [
        exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        f"--user-data-dir={work / 'profile'}", "--hide-scrollbars", f"--window-size={SIZE},{SIZE}",
        f"--screenshot={shot}", page.as_uri(),
    ]
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=60, check=False)
    if not shot.is_file():
        pytest.skip("chromium ran but wrote no screenshot (headless mode unavailable here)")
    with Image.open(shot) as im:
        return np.asarray(im.convert("RGB"), dtype=np.float64)[:SIZE, :SIZE] / 255.0


def test_animated_svg_plays_in_chromium(tmp_path: Path) -> None:
    exe = chromium()
    if exe is None:
        pytest.skip("no chromium / chromium-browser binary on PATH")
    shapes, mesh, vertices = scene()
    path = write_animated_svg(shapes, mesh, vertices, SIZE, FPS, tmp_path / "animation.svg")
    svg = path.read_text(encoding="utf-8")

    early = (1 + 0.5) / FPS  # middle of frame 1
    late = (5 + 0.5) / FPS  # middle of frame 5
    a = screenshot(exe, svg, early, tmp_path, "a")
    b = screenshot(exe, svg, late, tmp_path, "b")
    a2 = screenshot(exe, svg, early, tmp_path, "a2")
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
    wrapped = screenshot(exe, svg, early + N / FPS, tmp_path, "wrapped")
    assert np.abs(wrapped - a).mean() < 0.5 / 255
