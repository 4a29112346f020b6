"""The body-part labels' editor (:mod:`flexiclip.ui.labels_editor`): rows round-trip, bad rows are one
line, and edited labels reach the run's rig.json and the part choices (through the page too)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from flexiclip.errors import InputError
from flexiclip.examples import example_path
from flexiclip.ui.labels_editor import label_rows, parse_label_rows, part_names
from flexiclip.ui.previews import ClipartView

from tests._support.browser import app_page, chromium

CHROMIUM = chromium() or "/usr/bin/chromium"


@pytest.fixture(scope="module")
def pip() -> ClipartView:
    return ClipartView(example_path("pip.svg"), size=64)


def test_rows_round_trip_and_an_edit_changes_only_its_part(pip: ClipartView) -> None:
    body = pip.body
    rows = label_rows(body)
    same = parse_label_rows(rows, pip.rig.keypoints, pip.rig.edges, body)
    assert [(p.name, p.chain, p.base) for p in same.parts] == [(p.name, p.chain, p.base) for p in body.parts]
    first = body.parts[0]
    edited = rows.replace(f"-> {first.name}", "-> tail", 1)
    new = parse_label_rows(edited, pip.rig.keypoints, pip.rig.edges, body)
    assert new.parts[0].name == "tail" and new.parts[0].chain == first.chain and new.parts[0].base == first.base
    assert part_names(new)[1:] == part_names(body)[1:]


@pytest.mark.parametrize(("row", "says"), [("1 2 left arm", "write keypoints then a name"),
                                           ("1 2 -> elbow", "unknown label 'elbow'"),
                                           ("1 99 -> tail", "keypoint 99 does not exist")])
def test_bad_rows_are_one_line_naming_the_row(pip: ClipartView, row: str, says: str) -> None:
    with pytest.raises(InputError, match=says) as err:
        parse_label_rows(f"0 -> head\n{row}", pip.rig.keypoints, pip.rig.edges, pip.body)
    assert "row 2" in str(err.value) and "\n" not in str(err.value)


@pytest.mark.slow
def test_page_labels_edit_reaches_the_run(tmp_path_factory: pytest.TempPathFactory) -> None:
    pytest.importorskip("gradio")
    sync_api = pytest.importorskip("playwright.sync_api")
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (.ci/run installs Debian's chromium)")
    from tests._support.ui_server import UIServer

    tmp = tmp_path_factory.mktemp("ui_labels")
    server = UIServer(tmp / "workdir")
    try:
        with sync_api.sync_playwright() as p:
            with app_page(p, CHROMIUM, server.url, height=1400) as page:
                page.click("#load")  # the bundled example, Pip
                page.wait_for_selector("#status >> text=keypoints", timeout=120_000)
                box = page.locator("#part-labels textarea")
                page.wait_for_function("() => document.querySelector('#part-labels textarea').value.includes('->')",
                                       timeout=60_000)
                rows = box.input_value()
                first = rows.splitlines()[0]
                chain, name = (s.strip() for s in first.split("->"))
                box.fill(rows.replace(first, f"{chain} -> tail", 1))
                page.click("#apply-labels")
                page.wait_for_selector("#status >> text=part labels set", timeout=60_000)
                assert "tail" in page.inner_text("#status")
                page.wait_for_selector("#part >> text=parts of this rig: tail", timeout=30_000)
                page.screenshot(path=str(tmp / "labels.png"), full_page=True)
                page.locator("#part input, #part textarea").first.fill("tail")
                for sel, value in (("#frames", "3"), ("#size", "48"), ("#steps", "1")):
                    page.locator(f"{sel} input").fill(value)
                page.click("#animate")
                page.wait_for_selector("#run-status >> text=done: run_001", timeout=300_000)
    finally:
        server.stop()
    (run,) = (tmp / "workdir" / "sessions").glob("*/runs/run_001")
    parts = json.loads((run / "rig.json").read_text())["parts"]
    assert any(p["label"] == "tail" and " ".join(map(str, p["chain"])) == chain for p in parts), parts
    assert not any(f"{p.get('side') or ''} {p['label']}".strip() == name for p in parts), (name, parts)
