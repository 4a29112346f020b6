"""``flexiclip ui`` end to end: a server in a subprocess, driven by ``gradio_client`` and
by a real headless Chromium (Playwright)."""

from __future__ import annotations

import shutil
import threading
import time
import urllib.parse
import urllib.request
import zipfile
from pathlib import Path

import httpx
import pytest

pytest.importorskip("gradio")
gradio_client = pytest.importorskip("gradio_client")

from tests._support.browser import chromium
from tests._support.cliparts import EXAMPLES
from tests._support.ui_server import UIServer, gif_frames

import flexiclip
from flexiclip.ui.motion_sources import builtin_motions

PIP = EXAMPLES / "pip.svg"
HOSTILE = ('<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY a "aaaaaaaa"><!ENTITY b "&a;&a;&a;&a;">]>'
           '<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"><text>&b;</text></svg>')
CHROMIUM = chromium() or "/usr/bin/chromium"
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync"]

pytestmark = pytest.mark.slow


def api_motion() -> tuple[str, str, list[str]]:
    """(motion, prompt, extra server options) for the API runs: a built-in motion when this
    version has them (``sway`` preferred), else a text prompt with the tiny random test model."""
    motions = builtin_motions()
    if motions:
        return ("sway" if "sway" in motions else next(iter(motions))), "", []
    return "", "a character waving", ["--model", "tiny-random"]


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    root = tmp_path_factory.mktemp("ui")
    srv = UIServer(root / "workdir", extra=api_motion()[2])
    yield srv
    srv.stop()


def client(server: UIServer, downloads: Path | None = None):
    kw = {} if downloads is None else {"download_files": str(downloads)}
    return gradio_client.Client(server.url, verbose=False, **kw)


def test_server_answers_http_on_localhost_only(server: UIServer) -> None:
    with urllib.request.urlopen(server.url, timeout=10) as r:
        assert r.status == 200 and b"FlexiClip" in r.read()
    info = client(server).view_api(return_format="dict", print_info=False)
    assert "/animate" in info["named_endpoints"]
    assert f"Running on local URL:  http://127.0.0.1:{server.port}" in server.log.read_text()


def test_api_animates_then_refuses_a_hostile_svg_and_keeps_serving(server: UIServer, tmp_path: Path) -> None:
    motion, prompt, _ = api_motion()
    c = client(server, tmp_path / "downloads")
    clip = tmp_path / "pip.svg"  # copied alone: the server rigs it automatically
    shutil.copyfile(PIP, clip)
    gif, run_zip = c.predict(gradio_client.handle_file(str(clip)), motion, prompt, 6, 64, 3, 0, api_name="/animate")
    assert gif_frames(gif) == 6
    with zipfile.ZipFile(run_zip) as zf:
        names = zf.namelist()
    assert any(n.endswith("/animation.gif") for n in names) and any(n.endswith("/config.yaml") for n in names)
    hostile = tmp_path / "evil.svg"
    hostile.write_text(HOSTILE)
    with pytest.raises(Exception, match="flexiclip: error: .*DOCTYPE"):
        c.predict(gradio_client.handle_file(str(hostile)), motion, prompt, 6, 64, 3, 0, api_name="/animate")
    with pytest.raises(Exception, match="flexiclip: error: give a built-in motion"):
        c.predict(gradio_client.handle_file(str(clip)), "", "", 6, 64, 3, 0, api_name="/animate")
    huge = tmp_path / "huge.svg"  # over the 20 MB upload limit: refused before our code runs
    huge.write_bytes(b"<svg xmlns='http://www.w3.org/2000/svg'>" + b" " * (21 * 1024 * 1024) + b"</svg>")
    with pytest.raises(ValueError, match="exceeds the maximum file size"):  # the client reads the server's limit
        c.predict(gradio_client.handle_file(str(huge)), motion, prompt, 6, 64, 3, 0, api_name="/animate")
    with huge.open("rb") as f:  # and the server refuses a direct upload
        r = httpx.post(server.url + "gradio_api/upload", files={"files": ("huge.svg", f, "image/svg+xml")},
                       timeout=60)
    assert r.status_code == 413
    assert not list(server.workdir.rglob("huge.svg"))
    assert server.alive()
    gif, _ = c.predict(gradio_client.handle_file(str(clip)), motion, prompt, 4, 48, 1, 1, api_name="/animate")
    assert gif_frames(gif) == 4
    # the server keeps uploads, runs and Gradio's own cache in its work folder
    sessions = list((server.workdir / "sessions").iterdir())
    assert sessions and all((s / "inputs").is_dir() for s in sessions)
    assert len(list((server.workdir / "sessions").glob("*/runs/run_*/animation.gif"))) >= 2
    cached = {p.name for p in (server.workdir / "gradio").rglob("*") if p.is_file()}
    assert {"pip.svg", "animation.gif"} <= cached
    assert not list(server.workdir.rglob("evil.svg"))  # a refused upload is deleted, Gradio's copy too


def test_api_runs_queue_one_at_a_time(server: UIServer, tmp_path: Path) -> None:
    motion, prompt, _ = api_motion()
    clip = tmp_path / "pip.svg"
    shutil.copyfile(PIP, clip)
    jobs = [client(server).submit(gradio_client.handle_file(str(clip)), motion, prompt, 4, 48, 2, s,
                                  api_name="/animate") for s in (0, 1)]
    ranks: list[int] = []

    def watch() -> None:
        while not all(j.done() for j in jobs):
            for j in jobs:
                st = j.status()
                if st.code == gradio_client.utils.Status.IN_QUEUE and st.rank is not None:
                    ranks.append(st.rank)
            time.sleep(0.05)

    w = threading.Thread(target=watch)
    w.start()
    zips = [Path(j.result(timeout=300)[1]) for j in jobs]
    w.join()
    spans = []
    for z in zips:  # each run: from its config.yaml to its contact sheet (written last)
        with zipfile.ZipFile(z) as zf:
            stamp = {Path(i.filename).name: time.mktime(i.date_time + (0, 0, -1)) for i in zf.infolist()}
        spans.append((stamp["config.yaml"], stamp["contact_sheet.png"]))
    (_, first_end), (second_start, _) = sorted(spans)
    assert first_end <= second_start + 2  # zip times have 2 s resolution
    assert ranks, "the waiting job was never told its place in the queue"


def test_browser_upload_pose_animate_shows_the_gif(server: UIServer, tmp_path: Path) -> None:
    sync_api = pytest.importorskip("playwright.sync_api")
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (.ci/run installs Debian's chromium)")
    clip = tmp_path / "pip.svg"
    shutil.copyfile(PIP, clip)
    kp = flexiclip.load(clip, size=256).rig.keypoints  # the automatic rig the page builds too
    shot = tmp_path / "ui_after_run.png"
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
        try:
            page = browser.new_page(viewport={"width": 1500, "height": 1400})
            page.goto(server.url)
            page.wait_for_selector("#load", timeout=60_000)
            page.locator("#clipart-upload input[type=file]").set_input_files(str(clip))
            page.wait_for_selector("#clipart-upload >> text=pip.svg", timeout=30_000)
            page.click("#load")
            page.wait_for_selector("#status >> text=keypoints", timeout=60_000)
            page.get_by_role("radio", name="Key poses").check()
            img = page.locator("#pose-image img")

            def click_canvas(x: float, y: float) -> None:
                # the pose image is replaced after each edit: wait until the new one has loaded
                natural = img.evaluate("e => (e.complete && e.naturalWidth) ? e.naturalWidth : new Promise("
                                       "r => e.addEventListener('load', () => r(e.naturalWidth), {once: true}))")
                box = img.bounding_box()
                f = box["width"] / natural
                page.mouse.click(box["x"] + x * 2 * f, box["y"] + y * 2 * f)

            click_canvas(*kp[8])  # pick the left hand ...
            page.wait_for_selector("#status >> text=keypoint 8 picked", timeout=30_000)
            click_canvas(kp[8][0] - 10, kp[8][1] - 60)  # ... and raise it at t = 0.5
            page.wait_for_selector("#status >> text=keypoint 8 moved", timeout=30_000)
            assert "8: (-10, -60)" in page.inner_text("#key-table")
            time_box = page.locator("#key-time input[type=number]")
            time_box.fill("0.25")
            time_box.press("Enter")  # another key time: no key there yet, the rest pose is shown
            page.wait_for_selector("#status >> text=t = 0.25: no key pose yet", timeout=30_000)
            time_box.fill("0.5")
            time_box.press("Enter")
            page.wait_for_selector("#status >> text=t = 0.5: key pose", timeout=30_000)
            for sel, value in (("#frames", "6"), ("#size", "64"), ("#steps", "3")):
                page.locator(f"{sel} input").fill(value)
            page.click("#animate")
            page.wait_for_selector("#result-gif img[src*='.gif']", timeout=240_000)
            page.wait_for_selector("#run-status >> text=done", timeout=30_000)
            src = page.locator("#result-gif img").get_attribute("src")
            page.screenshot(path=str(shot), full_page=True)
        finally:
            browser.close()
    with urllib.request.urlopen(urllib.parse.urljoin(server.url, src), timeout=10) as r:
        gif = tmp_path / "shown.gif"
        gif.write_bytes(r.read())
    assert gif_frames(str(gif)) == 6
    assert shot.stat().st_size > 10_000
    # the page's run went into a session folder of its own under the work folder
    assert list((server.workdir / "sessions").glob("*/runs/run_001/animation.gif"))
    print(f"screenshot: {shot}")
