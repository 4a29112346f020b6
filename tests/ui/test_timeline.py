"""The key-pose editor's timeline scrub (:mod:`flexiclip.ui.timeline`): the in-between of any
frame from the run's own interpolation, with onion skins; through the page, with the rig line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from flexiclip.guidance.keyframes import load_keyframes
from flexiclip.rig.rig_json import load_rig_json
from flexiclip.train.components import KeyPoses
from flexiclip.ui.pose_editor import PoseEditor
from flexiclip.ui.timeline import scrub

from tests._support.browser import app_page, chromium
from tests._support.cliparts import SHARED_CLIPARTS

CHROMIUM = chromium() or "/usr/bin/chromium"
EDGES = np.array([[0, 1], [1, 2], [2, 3]])


def chain_editor() -> PoseEditor:
    rest = np.array([[10.0, 50.0], [30.0, 50.0], [50.0, 50.0], [70.0, 50.0]])
    ed = PoseEditor(rest=rest, size=100)
    ed.keys[0.5] = {3: (0.0, -30.0)}
    return ed


def test_scrub_gives_the_runs_in_betweens_and_the_neighbouring_keys(tmp_path: Path) -> None:
    ed = chain_editor()
    path = ed.save(tmp_path / "keys.json")
    times, poses, loop = load_keyframes(path, ed.rest, 100)  # what the run reads
    targets = KeyPoses(times, poses, loop, EDGES).in_betweens(8)
    for t in np.linspace(0, 1, 17):
        s = scrub(ed, EDGES, 8, float(t))
        np.testing.assert_allclose(s.pose, targets[s.frame], atol=1e-9)
        assert s.frame == min(round(t * 8), 7)  # a loop of 8 frames: t = k / 8
    mid = scrub(ed, EDGES, 8, 0.25)  # between the rest start and the raised key
    assert not mid.on_key and 0 < mid.pose[3, 1] < 50 and mid.pose[3, 1] > 20
    np.testing.assert_allclose(mid.previous, ed.rest)
    np.testing.assert_allclose(mid.following[3], [70, 20])
    assert scrub(ed, EDGES, 8, 0.5).on_key
    late = scrub(ed, EDGES, 8, 0.75)  # on its way back: the key before, the loop's start after
    np.testing.assert_allclose(late.previous[3], [70, 20])
    np.testing.assert_allclose(late.following, ed.rest)
    ed.loop = False  # an open clip of 8 frames: t = k / 7, the last key held to the end
    s = scrub(ed, EDGES, 8, 1.0)
    assert s.frame == 7 and s.t == 1.0
    np.testing.assert_allclose(s.pose[3], [70, 20], atol=1e-9)
    bare = scrub(PoseEditor(rest=ed.rest, size=100), EDGES, 8, 0.4)
    assert bare.previous is None and np.array_equal(bare.pose, ed.rest)
    assert json.loads(mid.to_json())["frame"] == mid.frame


@pytest.mark.slow
def test_page_scrub_and_rig_line(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Through the page: an AniClipart upload says its rig (after Load and after the run), and the
    scrubbed keypoints are the run's in-between targets of that frame."""
    pytest.importorskip("gradio")
    sync_api = pytest.importorskip("playwright.sync_api")
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (.ci/run installs Debian's chromium)")
    folder = SHARED_CLIPARTS / "man_jump"
    if not (folder / "man_jump.svg").is_file():
        pytest.skip("AniClipart clipart man_jump not here (../shared/cliparts)")
    from tests._support.ui_server import UIServer

    tmp = tmp_path_factory.mktemp("ui_timeline")
    keys = tmp / "keys.json"
    keys.write_text(json.dumps({"format": "flexiclip-keyframes", "version": 1, "size": 256, "loop": True,
                                "keyframes": [{"t": 0.5, "offsets": {"3": [24, -30], "6": [-20, -10]}}]}))
    server = UIServer(tmp / "workdir")
    frames, size = 9, 64
    try:
        with sync_api.sync_playwright() as p:
            with app_page(p, CHROMIUM, server.url, height=1400) as page:
                page.locator("#clipart-upload input[type=file]").set_input_files(str(folder / "man_jump.svg"))
                page.locator("#rig-upload input[type=file]").set_input_files(
                    [str(folder / "man_jump_keypoint.svg"), str(folder / "man_jump_skeleton.txt")])
                page.wait_for_selector("#rig-upload >> text=man_jump_skeleton", timeout=60_000)
                page.click("#load")
                page.wait_for_selector("#status >> text=keypoints", timeout=120_000)
                line = "from man_jump_keypoint.svg + man_jump_skeleton.txt (AniClipart files)"
                assert "rig: " in page.inner_text("#status") and line in page.inner_text("#status")
                page.get_by_role("radio", name="Key poses").check()
                page.locator("#keys-upload input[type=file]").set_input_files(str(keys))
                page.wait_for_selector("#status >> text=loaded", timeout=60_000)
                for sel, value in (("#frames", str(frames)), ("#size", str(size)), ("#steps", "1")):
                    page.locator(f"{sel} input").fill(value)
                    page.locator(f"{sel} input").press("Enter")
                shown = {}
                for t, k in ((0.25, 2), (0.5, 4)):
                    box = page.locator("#scrub-time input[type=number]")
                    box.fill(str(t))
                    box.press("Enter")
                    page.wait_for_selector(f"#scrub-status >> text=frame {k} of {frames}", timeout=60_000)
                    shown[k] = np.asarray(json.loads(page.locator("#scrub-keypoints textarea").input_value())
                                          ["keypoints"])
                page.screenshot(path=str(tmp / "timeline.png"), full_page=True)
                page.click("#animate")
                page.wait_for_selector("#run-status >> text=done: run_001", timeout=300_000)
                assert line in page.inner_text("#run-status")
    finally:
        server.stop()
    (run,) = (tmp / "workdir" / "sessions").glob("*/runs/run_001")
    rig = load_rig_json(run / "rig.json", size)
    times, poses, loop = load_keyframes(run / "keyframes.json", rig.keypoints, size)
    targets = KeyPoses(times, poses, loop, rig.edges).in_betweens(frames) * (256 / size)  # the editor's canvas
    trajectories = np.asarray(json.loads((run / "trajectories.json").read_text())["keypoints"]) * (256 / size)
    for k, pose in shown.items():
        assert np.abs(pose - targets[k]).max() < 0.5, (k, np.abs(pose - targets[k]).max())
    assert np.abs(shown[4] - trajectories[4]).max() < 0.5  # a key frame: the run reaches it exactly
    print(f"in-between frame 2: scrub vs the trained trajectories {np.abs(shown[2] - trajectories[2]).max():.2f} px "
          f"(editor canvas px), vs the run's targets {np.abs(shown[2] - targets[2]).max():.2g} px")
