"""Issue 23, slice 4, through a real ``flexiclip ui``: motion files (page and API), bundled clips,
the offline prompt's choice, and the new outputs (WebP, sprite sheet, sticker) as downloads."""

from __future__ import annotations

import gzip
import json
import zipfile
from pathlib import Path

import httpx
import numpy as np
import pytest

pytest.importorskip("gradio")
gradio_client = pytest.importorskip("gradio_client")

from tests._support.browser import app_page, chromium  # noqa: E402
from tests._support.cliparts import EXAMPLES  # noqa: E402
from tests._support.mocap import arm_swing_poses, write_bvh  # noqa: E402
from tests._support.ui_server import UIServer, gif_frames  # noqa: E402

PIP = EXAMPLES / "pip.svg"
CHROMIUM = chromium() or "/usr/bin/chromium"
#: Motion files that must be refused with their reason (name → text, what the reason says).
HOSTILE_MOTION = {
    "deep.json": ("[" * 50_000 + "]" * 50_000, "deep.json"),
    "frames.bvh": ("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\nEnd Site\n"
                   "{\nOFFSET 0 1 0\n}\n}\nMOTION\nFrames: 900000000\nFrame Time: 0.03\n0 0 0\n", "900000000 frames"),
    "junk.bvh": ("<script>alert(1)</script>", "junk.bvh: not a BVH file (no HIERARCHY line)"),
}

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    srv = UIServer(tmp_path_factory.mktemp("ui_motion") / "workdir")
    yield srv
    srv.stop()


def test_api_motion_files_and_bundled_clips_and_hostile_ones_refused(server: UIServer, tmp_path: Path) -> None:
    c = gradio_client.Client(server.url, verbose=False, download_files=str(tmp_path / "dl"))
    clip = gradio_client.handle_file(str(PIP))
    bvh = write_bvh(tmp_path / "swing.bvh", arm_swing_poses(12))
    gif, run_zip = c.predict(clip, "", "", 4, 48, 1, 0, None, gradio_client.handle_file(str(bvh)), api_name="/animate")
    assert gif_frames(gif) == 4
    with zipfile.ZipFile(run_zip) as zf:
        names = {Path(n).name for n in zf.namelist()}
        config = next(zf.read(n).decode() for n in zf.namelist() if n.endswith("config.yaml"))
    assert {"retarget.json", "keyframes.json", "animation.webp"} <= names
    assert "motion: null" in config and str(server.workdir.resolve()) not in config
    for name, (text, says) in HOSTILE_MOTION.items():
        bad = tmp_path / name
        bad.write_text(text)
        with pytest.raises(Exception) as err:
            c.predict(clip, "", "", 4, 48, 1, 0, None, gradio_client.handle_file(str(bad)), api_name="/animate")
        line = str(err.value).strip()
        assert line.startswith("flexiclip: error: ") and says in line and "\n" not in line, (name, line)
    assert not list(server.workdir.rglob("deep.json")) and not list(server.workdir.rglob("frames.bvh"))
    gif, _ = c.predict(clip, "punch", "", 3, 32, 1, 0, api_name="/animate")  # a bundled mocap clip by name
    assert gif_frames(gif) == 3 and server.alive()


def _fetch(page, server: UIServer, name: str, dest: Path) -> Path:
    """The download link named ``name`` of the page's Downloads box, fetched to ``dest``."""
    href = page.locator(f"#downloads a[download='{name}']").first.get_attribute("href")
    assert href, name
    url = href if href.startswith("http") else server.url.rstrip("/") + "/" + href.lstrip("/")
    dest.write_bytes(httpx.get(url, timeout=60).content)
    return dest


def test_page_motion_file_offline_prompt_and_new_downloads(server: UIServer, tmp_path: Path) -> None:
    from PIL import Image

    sync_api = pytest.importorskip("playwright.sync_api")
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (.ci/run installs Debian's chromium)")
    bvh = write_bvh(tmp_path / "swing.bvh", arm_swing_poses(12))
    once = tmp_path / "once.json"  # Pip's wave, not looping
    once.write_text(json.dumps({**json.loads((EXAMPLES / "pip_wave_keyframes.json").read_text()), "loop": False}))
    junk = tmp_path / "junk.bvh"
    junk.write_text(HOSTILE_MOTION["junk.bvh"][0])
    with sync_api.sync_playwright() as p:
        with app_page(p, CHROMIUM, server.url, height=1600) as page:
            page.click("#load")  # the bundled example
            page.wait_for_selector("#status >> text=keypoints", timeout=60_000)
            page.locator("#source").get_by_label("Text prompt", exact=True).check()  # the offline prompt: its pick
            page.get_by_placeholder("a man dancing").fill("a boxer throws a punch")
            page.wait_for_selector("text=the prompt picks the motion 'punch'", timeout=60_000)
            page.locator("#source").get_by_label("Key poses", exact=True).check()  # a file's loop is the box's
            loop = page.get_by_label("Loop (return to the first pose)")
            assert loop.is_checked()
            page.locator("#keys-upload input[type=file]").set_input_files(str(once))
            page.wait_for_selector("#status >> text=from once.json", timeout=60_000)
            for _ in range(60):
                if not loop.is_checked():
                    break
                page.wait_for_timeout(1000)
            assert not loop.is_checked()
            page.locator("#source").get_by_label("Motion file", exact=True).check()
            page.locator("#motion-upload input[type=file]").set_input_files(str(junk))
            page.wait_for_selector("#motion-status >> text=flexiclip: error:", timeout=60_000)
            assert page.inner_text("#motion-status").strip() == (  # the reader's whole reason, no server path
                "flexiclip: error: junk.bvh: not a BVH file (no HIERARCHY line)")
            page.locator("#motion-upload button[aria-label='Clear']").first.click()
            page.locator("#motion-upload input[type=file]").set_input_files(str(bvh))
            page.wait_for_selector("#motion-status >> text=motion file swing.bvh: bvh, 12 frames", timeout=60_000)
            for sel, value in (("#frames", "4"), ("#size", "64"), ("#steps", "1")):
                page.locator(f"{sel} input").fill(value)
            page.get_by_text("Outputs (a transparent WebP").click()
            page.locator("#spritesheet input").check()
            page.locator("#telegram input").check()
            page.click("#animate")
            page.wait_for_selector("#run-status >> text=done: run_001", timeout=300_000)
            page.screenshot(path=str(tmp_path / "page.png"), full_page=True)  # to look at
            page.wait_for_selector("#downloads a[download='animation_sheet.png']", timeout=30_000)
            assert "motion file swing.bvh" in page.inner_text("#run-status")
            webp = _fetch(page, server, "animation.webp", tmp_path / "a.webp")
            sheet = _fetch(page, server, "animation_sheet.png", tmp_path / "sheet.png")
            tgs = _fetch(page, server, "animation.tgs", tmp_path / "a.tgs")
    with Image.open(webp) as im:
        assert im.format == "WEBP" and im.n_frames == 4
        alpha = np.asarray(im.convert("RGBA"))[..., 3]
        assert alpha.min() == 0 and alpha.max() == 255  # transparent around the drawing
    with Image.open(sheet) as im:
        assert im.format == "PNG" and im.width >= 2 * 64
    pytest.importorskip("lottie")
    from flexiclip.export.telegram import validate_tgs

    assert validate_tgs(tgs.read_bytes()) == []
    assert json.loads(gzip.decompress(tgs.read_bytes()))["w"] == 512
