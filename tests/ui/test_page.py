"""Issue 23 through a real ``flexiclip ui``: the user's AniClipart rig, motion files, several
clients at once (``gradio_client``), and the run states as the page shows them (Playwright
with Debian's Chromium)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gradio")
gradio_client = pytest.importorskip("gradio_client")

from tests._support.browser import chromium
from tests._support.cliparts import EXAMPLES, SHARED_CLIPARTS
from tests._support.ui_server import UIServer, gif_frames

from flexiclip.rig.aniclipart import read_keypoint_svg

PIP = EXAMPLES / "pip.svg"
CHROMIUM = chromium() or "/usr/bin/chromium"
SCRIPT_SVG = ('<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"><script>alert(1)</script>'
              '<rect width="10" height="10"/></svg>')

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    srv = UIServer(tmp_path_factory.mktemp("ui_page") / "workdir")
    yield srv
    srv.stop()


def aniclipart(name: str) -> Path:
    if (SHARED_CLIPARTS / name / f"{name}.svg").is_file():
        return SHARED_CLIPARTS / name
    pytest.skip(f"AniClipart clipart {name} not here (../shared/cliparts)")


def test_an_aniclipart_upload_brings_its_own_rig_and_the_zip_travels(server: UIServer, tmp_path: Path) -> None:
    folder = aniclipart("man_jump")
    c = gradio_client.Client(server.url, verbose=False, download_files=str(tmp_path / "dl"))
    rig_files = [gradio_client.handle_file(str(folder / f"man_jump{s}"))
                 for s in ("_keypoint.svg", "_skeleton.txt")]
    gif, run_zip = c.predict(gradio_client.handle_file(str(folder / "man_jump.svg")), "sway", "", 4, 64, 1, 0,
                             rig_files, None, api_name="/animate")
    assert gif_frames(gif) == 4
    with zipfile.ZipFile(run_zip) as zf:
        zf.extractall(tmp_path / "unzipped")
    (run,) = (tmp_path / "unzipped").iterdir()
    rig = json.loads((run / "rig.json").read_text())
    expected = read_keypoint_svg(folder / "man_jump_keypoint.svg", int(rig["size"]))
    assert len(rig["keypoints"]) == len(expected) == 13
    np.testing.assert_allclose(rig["keypoints"], expected, atol=1e-6)  # the user's points, not an automatic rig
    config = (run / "config.yaml").read_text()
    assert str(server.workdir.resolve()) not in config and config.startswith("clipart: man_jump.svg\n")
    assert (run / "man_jump.svg").is_file()
    # the zip travels: `flexiclip export` elsewhere needs no --clipart
    done = subprocess.run([sys.executable, "-c", "import sys; from flexiclip.cli import main; sys.exit(main())",
                           "export", str(run), "--svg", "--threads", "1"], capture_output=True, text=True, timeout=300,
                          cwd=tmp_path)
    assert done.returncode == 0, done.stderr


def test_a_motion_file_and_four_clients_at_once(server: UIServer, tmp_path: Path) -> None:
    clip = tmp_path / "pip.svg"
    shutil.copyfile(PIP, clip)

    def one(frames: int) -> tuple[int, str]:
        c = gradio_client.Client(server.url, verbose=False, download_files=str(tmp_path / f"dl{frames}"))
        if frames == 3:  # key poses from a file, on Pip's own rig (uploaded as rig.json)
            name, rig, keys = "", [gradio_client.handle_file(str(EXAMPLES / "pip_rig.json"))], \
                gradio_client.handle_file(str(EXAMPLES / "pip_wave_keyframes.json"))
        else:
            name, rig, keys = "sway", None, None
        gif, run_zip = c.predict(gradio_client.handle_file(str(clip)), name, "", frames, 48, 1, frames, rig, keys,
                                 api_name="/animate")
        return gif_frames(gif), run_zip

    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(one, (3, 4, 5, 6)))
    assert [n for n, _ in results] == [3, 4, 5, 6]  # each client got its own run
    assert len({Path(z).read_bytes() for _, z in results}) == 4
    assert server.alive()


def test_page_run_states_cancel_and_full_errors(server: UIServer, tmp_path: Path) -> None:
    sync_api = pytest.importorskip("playwright.sync_api")
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (.ci/run installs Debian's chromium)")
    bad = tmp_path / "script.svg"
    bad.write_text(SCRIPT_SVG)
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--headless", "--no-sandbox", "--disable-gpu"])
        try:
            page = browser.new_page(viewport={"width": 1500, "height": 1400})
            page.goto(server.url)
            page.wait_for_selector("#load", timeout=60_000)
            page.click("#load")  # the bundled example
            page.wait_for_selector("#status >> text=keypoints", timeout=60_000)
            assert "rig: 13 keypoints from pip_rig.json (found beside the clipart)" in page.inner_text("#status")
            for sel, value in (("#frames", "4"), ("#size", "48"), ("#steps", "1")):
                page.locator(f"{sel} input").fill(value)
            page.click("#animate")
            page.wait_for_selector("#run-status >> text=done: run_001", timeout=240_000)
            page.wait_for_selector("#result-gif img[src*='animation.gif']", timeout=30_000)
            for sel, value in (("#frames", "12"), ("#size", "128"), ("#steps", "2000")):  # slow steps: no
                page.locator(f"{sel} input").fill(value)  # early plateau stop before the Cancel lands
            page.click("#animate")  # the next run: run_001's results leave the screen at once
            page.wait_for_selector("#run-status >> text=running run_002: step", timeout=240_000)
            assert page.locator("#result-gif img").count() == 0
            page.click("#cancel")
            page.wait_for_selector("#run-status >> text=cancelled: run_002 cancelled at step", timeout=300_000)
            assert "done" not in page.inner_text("#run-status")
            assert page.locator("#result-gif img").count() == 0 and "run_001" not in page.inner_text("#downloads")
            assert not list(server.workdir.glob("sessions/*/runs/run_002"))
            page.locator("#clipart-upload input[type=file]").set_input_files(str(bad))
            page.wait_for_selector("#clipart-upload >> text=script.svg", timeout=120_000)  # a loaded machine
            page.click("#load")
            page.wait_for_selector("#status >> text=flexiclip: error:", timeout=60_000)
            assert page.inner_text("#status").strip() == (
                "flexiclip: error: script.svg: <script> elements are not allowed in SVG input")
        finally:
            browser.close()
    assert "Watermarking for SVG" not in server.log.read_text()  # no warning per run


HOSTILE = {
    "script.svg": SCRIPT_SVG,
    "entities.svg": ('<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY a "aaaaaaaa"><!ENTITY b "&a;&a;&a;&a;">]>'
                     '<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"><text>&b;</text></svg>'),
    "external.svg": ('<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" width="10" '
                     'height="10"><image xlink:href="http://127.0.0.1:9/x.png" width="10" height="10"/></svg>'),
    "use_bomb.svg": ('<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" width="10" '
                     'height="10"><defs><rect id="a" width="1" height="1"/>'
                     + "".join(f'<g id="{c}"><use xlink:href="#{p}"/><use xlink:href="#{p}"/><use xlink:href="#{p}"/>'
                               f'<use xlink:href="#{p}"/></g>' for p, c in zip("abcdefghij", "bcdefghijk"))
                     + '</defs><use xlink:href="#k"/></svg>'),
    "not_svg.svg": "this is not XML <at all>",
}


def test_the_hostile_corpus_is_refused_with_the_command_lines_full_reason(server: UIServer, tmp_path: Path) -> None:
    c = gradio_client.Client(server.url, verbose=False, download_files=str(tmp_path / "dl"))
    for name, text in HOSTILE.items():
        bad = tmp_path / name
        bad.write_text(text)
        cli = subprocess.run([sys.executable, "-c", "import sys; from flexiclip.cli import main; sys.exit(main())",
                              "prepare", str(bad), "--out", str(tmp_path / f"prep_{name}")],
                             capture_output=True, text=True, timeout=300)
        assert cli.returncode == 2, (name, cli.stderr)
        line = cli.stderr.strip().splitlines()[-1]
        with pytest.raises(Exception) as err:
            c.predict(gradio_client.handle_file(str(bad)), "sway", "", 4, 48, 1, 0, api_name="/animate")
        assert str(err.value).strip() == line, name  # the whole sentence, <...> included
    gif, _ = c.predict(gradio_client.handle_file(str(PIP)), "sway", "", 3, 32, 1, 0, api_name="/animate")
    assert gif_frames(gif) == 3 and server.alive()  # and the server keeps serving
