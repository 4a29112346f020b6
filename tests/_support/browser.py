"""Headless Chromium for the browser tests: find it, open the web app, take a picture of an SVG at an animation time."""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image


def chromium() -> str | None:
    """The ``chromium`` (or ``chromium-browser``) binary on PATH, or None."""
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(exe: str, svg: str, t: float, work: Path, tag: str, size: int) -> np.ndarray:
    """Chromium's picture of ``svg`` inlined in a page, paused at animation time ``t`` seconds.

    Returns ``(size, size, 3)`` RGB in [0, 1] of the page's top-left corner; skips the test
    where headless Chromium writes no screenshot.
    """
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
        f"--user-data-dir={work / 'profile'}", "--hide-scrollbars", f"--window-size={size},{size}",
        f"--screenshot={shot}", page.as_uri(),
    ]
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=60, check=False)
    if not shot.is_file():
        pytest.skip("chromium ran but wrote no screenshot (headless mode unavailable here)")
    with Image.open(shot) as im:
        return np.asarray(im.convert("RGB"), dtype=np.float64)[:size, :size] / 255.0


@contextmanager
def app_page(playwright: Any, exe: str, url: str, height: int = 1400) -> Iterator[Any]:
    """A headless Chromium page of the web app at ``url``, once its Load button is there; closed after.

    ``playwright`` is the ``sync_playwright()`` context; the page is 1500 × ``height`` px.
    """
    browser = playwright.chromium.launch(executable_path=exe, args=["--headless", "--no-sandbox", "--disable-gpu"])
    try:
        page = browser.new_page(viewport={"width": 1500, "height": height})
        page.goto(url)
        page.wait_for_selector("#load", timeout=60_000)
        yield page
    finally:
        browser.close()
