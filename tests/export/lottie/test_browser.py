"""The Lottie file plays in headless Chromium with lottie-web, beside the animated SVG."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from flexiclip.svg.resvg_render import render_svg_string
from flexiclip.export.svg.animated import animated_svg_string
from flexiclip.export.lottie.document import lottie_animation
from flexiclip.export.svg.frames import frame_svg_string
from flexiclip.mesh.build_mesh import build_mesh

import tests.export.lottie.test_paint as gradients
from tests._support.browser import chromium
from tests._support.cliparts import PAINT
from tests._support.lottie_tools import LOTTIE_WEB, node_file
from tests.export.lottie.test_paint import gradient_scene, reference_frame
from tests.export.svg.test_animated_browser import FPS, N, SIZE, scene

pytestmark = pytest.mark.browser

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars"]


# Headless Chromium runs no animation frames under --virtual-time-budget; timers it does run,
# so the page drives requestAnimationFrame by a 60 Hz timer and lottie-web's own clock plays.
RAF_BY_TIMER = ("<script>window.requestAnimationFrame=cb=>setTimeout(()=>cb(performance.now()),16);"
                "</script>")


def page(work: Path, tag: str, svg: str, doc: dict, script: str, size: int = SIZE) -> Path:
    """A page with the animated SVG on the left and a lottie-web player (SVG renderer) on the right."""
    path = work / f"page_{tag}.html"
    path.write_text(
        "<!DOCTYPE html><html><head><meta charset='utf-8'><style>html,body{margin:0;padding:0;background:#fff;"
        f"overflow:hidden}}#row{{display:flex}}#row>div{{width:{size}px;height:{size}px}}svg{{display:block}}"
        f"</style>{RAF_BY_TIMER}<script src='{node_file(LOTTIE_WEB).as_uri()}'></script></head><body><div id='row'>"
        f"<div id='smil'>{svg}</div><div id='lottie'></div></div><div id='out'></div><script>"
        f"const anim=lottie.loadAnimation({{container:document.getElementById('lottie'),renderer:'svg',"
        f"loop:true,autoplay:false,animationData:{json.dumps(doc)}}});{script}</script></body></html>",
        encoding="utf-8",
    )
    return path


def run_chromium(exe: str, work: Path, url: str, *extra: str, size: int = SIZE) -> str:
    # a margin around the page: small headless windows paint only part of their height
    cmd = [exe, *FLAGS, f"--user-data-dir={work / 'profile'}", f"--window-size={2 * size + 64},{size + 64}",
           *extra, url]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=90, check=False)
    return done.stdout


def at_frame(exe: str, work: Path, svg: str, doc: dict, k: int, fps: float = FPS,
             size: int = SIZE) -> tuple[np.ndarray, np.ndarray]:
    """(animated SVG, lottie-web) pictures with both paused at frame ``k``'s time."""
    t = (k + 0.5) / fps  # mid-frame for the discrete SMIL animation; lottie-web shows frame k exactly
    script = (f"const s=document.querySelector('#smil svg');s.pauseAnimations();s.setCurrentTime({t});"
              f"anim.goToAndStop({k},true);")
    shot = work / f"shot_{k}.png"
    run_chromium(exe, work, page(work, str(k), svg, doc, script, size).as_uri(), f"--screenshot={shot}",
                 "--virtual-time-budget=500", size=size)
    if not shot.is_file():
        pytest.skip("chromium ran but wrote no screenshot (headless mode unavailable here)")
    with Image.open(shot) as im:
        rgb = np.asarray(im.convert("RGB"), dtype=np.float64)[:size, : 2 * size] / 255.0
    return rgb[:, :size], rgb[:, size:]


def test_lottie_web_plays_the_export_beside_the_animated_svg(tmp_path: Path) -> None:
    exe = chromium()
    if exe is None:
        pytest.skip("no chromium / chromium-browser binary on PATH")
    shapes, mesh, vertices = scene()
    svg = animated_svg_string(shapes, mesh, vertices, SIZE, FPS)
    doc = lottie_animation(shapes, mesh, vertices, SIZE, FPS)

    smil1, lottie1 = at_frame(exe, tmp_path, svg, doc, 1)
    smil5, lottie5 = at_frame(exe, tmp_path, svg, doc, 5)
    assert np.abs(lottie1 - lottie5).mean() > 5.0 / 255  # its frames change over time
    for k, smil, lot in ((1, smil1, lottie1), (5, smil5, lottie5)):
        assert np.abs(lot - smil).mean() < 2.0 / 255  # the two players agree
        rgba = render_svg_string(frame_svg_string(shapes, mesh, vertices[k], SIZE), SIZE, SIZE)
        assert np.abs(lot - (rgba[..., :3] + 1.0 - rgba[..., 3:])).mean() < 2.0 / 255

    # Playing (autoplay, real timing): the frame shown advances at fr frames per second.
    shown = []
    for ms in (260, 640):
        script = (f"anim.play();setTimeout(()=>{{document.getElementById('out').textContent="
                  f"'frame='+anim.currentFrame}},{ms});")
        dom = run_chromium(exe, tmp_path, page(tmp_path, f"play{ms}", svg, doc, script).as_uri(),
                           "--dump-dom", "--virtual-time-budget=2000")
        found = re.search(r"frame=([0-9.]+)", dom)
        if found is None:
            pytest.skip("chromium ran but printed no DOM (headless mode unavailable here)")
        shown.append(float(found.group(1)))
    assert 0.0 < shown[0] < shown[1] < N, shown
    assert shown[1] - shown[0] == pytest.approx((640 - 260) / 1000 * FPS, abs=1.5), shown


def test_lottie_web_draws_moving_gradients(tmp_path: Path) -> None:
    exe = chromium()
    if exe is None:
        pytest.skip("no chromium / chromium-browser binary on PATH")
    shapes, mesh, vertices = gradient_scene()
    size = gradients.SIZE
    doc = lottie_animation(shapes, mesh, vertices, size, 10.0)
    svg = animated_svg_string(shapes, mesh, vertices, size, 10.0)  # flat paint: only the page layout matters
    k = gradients.N // 2
    _, lot = at_frame(exe, tmp_path, svg, doc, k, fps=10.0, size=size)
    want = reference_frame(shapes, mesh, vertices[k])
    err = np.abs(lot - want).mean() * 255
    still = np.abs(lot - reference_frame(shapes, mesh, mesh.vertices)).mean() * 255
    assert err < 2.0 and still > 5.0, (err, still)


@pytest.mark.parametrize("name", ["clipped", "clip_mask_badge.svg"])
def test_lottie_web_draws_clip_masks_and_parsed_gradients(tmp_path: Path, name: str) -> None:
    exe = chromium()
    if exe is None:
        pytest.skip("no chromium / chromium-browser binary on PATH")
    from flexiclip.clipart.load import load

    size = gradients.SIZE
    path = tmp_path / "badge.svg"
    data = PAINT / name
    path.write_text(gradients.CLIPPED if name == "clipped" else data.read_text(encoding="utf-8"), encoding="utf-8")
    clip = load(path, size=size)
    mesh = build_mesh(clip)
    v0 = mesh.vertices
    c = v0 - size / 2
    vertices = np.stack([v0, v0 + c * np.array([0.06, -0.04]) + np.array([3.0, 2.0])])
    doc = lottie_animation(clip.shapes, mesh, vertices, size, 10.0, source=clip.source)
    svg = animated_svg_string(clip.shapes, mesh, vertices, size, 10.0)
    _, lot = at_frame(exe, tmp_path, svg, doc, 1, fps=10.0, size=size)
    rgba = render_svg_string(frame_svg_string(clip.shapes, mesh, vertices[1], size, source=clip.source),
                             size, size)
    err = np.abs(lot - (rgba[..., :3] + 1.0 - rgba[..., 3:])).mean() * 255
    assert err < 2.0, err
