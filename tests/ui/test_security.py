"""Issue 25's probe, against a real ``flexiclip ui`` on 127.0.0.1: what the server serves, to whom,
what it fetches, and what one request may cost (``requests``-style HTTP with ``httpx``,
``gradio_client`` and Playwright with Debian's Chromium)."""

from __future__ import annotations

import shutil
import socket
import threading
import time
import zipfile
from pathlib import Path

import httpx
import pytest
from PIL import Image

pytest.importorskip("gradio")
gradio_client = pytest.importorskip("gradio_client")

from tests._support.browser import chromium
from tests._support.cliparts import EXAMPLES
from tests._support.ui_server import UIServer

PIP = EXAMPLES / "pip.svg"
CHROMIUM = chromium() or "/usr/bin/chromium"
HTML = b"<!DOCTYPE html><html><body><script>document.title='pwned';alert(1)</script></body></html>"
SCRIPT_SVG = (b'<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"><script>alert(1)</script>'
              b'<rect width="10" height="10"/></svg>')

pytestmark = pytest.mark.slow


class ProxyTrap:
    """A TCP listener the server is told to use as its HTTP(S) proxy: any outbound fetch lands here."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(16)
        self.port = int(self.sock.getsockname()[1])
        self.hits: list[bytes] = []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            with conn:
                conn.settimeout(2)
                try:
                    self.hits.append(conn.recv(200))
                except OSError:
                    self.hits.append(b"")

    @property
    def env(self) -> dict[str, str]:
        url = f"http://127.0.0.1:{self.port}"
        return {"HTTP_PROXY": url, "HTTPS_PROXY": url, "ALL_PROXY": url, "http_proxy": url, "https_proxy": url,
                "all_proxy": url, "NO_PROXY": "127.0.0.1,localhost", "no_proxy": "127.0.0.1,localhost"}


@pytest.fixture(scope="module")
def trap() -> ProxyTrap:
    return ProxyTrap()


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory, trap: ProxyTrap):
    root = tmp_path_factory.mktemp("ui_sec")
    srv = UIServer(root / "workdir", env=trap.env)
    yield srv
    srv.stop()


def client(server: UIServer, downloads: Path):
    return gradio_client.Client(server.url, verbose=False, download_files=str(downloads))


def upload(server: UIServer, name: str, data: bytes) -> str:
    r = httpx.post(server.url + "gradio_api/upload", files={"files": (name, data, "application/octet-stream")},
                   timeout=60)
    assert r.status_code == 200, r.text
    return str(r.json()[0])


def fetch(server: UIServer, path: str) -> httpx.Response:
    return httpx.get(server.url + "gradio_api/file=" + path, timeout=30)


def animate(server: UIServer, tmp_path: Path, clip: Path, motion: str = "sway", prompt: str = "",
            frames: object = 4, size: object = 48, steps: object = 1, seed: object = 0):
    c = client(server, tmp_path / "downloads")
    return c.predict(gradio_client.handle_file(str(clip)), motion, prompt, frames, size, steps, seed,
                     api_name="/animate")


def test_uploaded_html_and_script_svg_are_never_served_back(server: UIServer) -> None:
    for name, data in (("x.html", HTML), ("evil.svg", SCRIPT_SVG), ("svg-as.html", SCRIPT_SVG),
                       ("page.htm", HTML), ("x.png", HTML)):
        path = upload(server, name, data)
        for r in (fetch(server, path), httpx.head(server.url + "gradio_api/file=" + path, timeout=30),
                  httpx.get(server.url + "gradio_api/file=" + path.replace("/", "%2F"), timeout=30)):
            assert r.status_code == 404, (name, r.status_code)
            assert "text/html" not in r.headers.get("content-type", "")
            assert "svg" not in r.headers.get("content-type", "")
            assert r.headers.get("x-content-type-options") == "nosniff"
            assert b"<script>" not in r.content


def test_results_are_unguessable_attachments_and_the_zip_holds_no_server_path(server: UIServer,
                                                                              tmp_path: Path) -> None:
    clip = tmp_path / "pip.svg"
    shutil.copyfile(PIP, clip)
    gif, run_zip = animate(server, tmp_path, clip)
    root = str(server.workdir.resolve())
    with zipfile.ZipFile(run_zip) as zf:
        names = zf.namelist()
        for name in names:
            data = zf.read(name)
            assert root.encode() not in data and b"/sessions/" not in data, name
        config = zf.read(next(n for n in names if n.endswith("/config.yaml"))).decode()
    import yaml

    cfg = yaml.safe_load(config)
    for key in ("clipart", "out", "rig", "keyframes", "keypoints", "skeleton", "layers", "target"):
        assert cfg.get(key) is None or not Path(str(cfg[key])).is_absolute(), (key, cfg[key])
    assert any(n.endswith("/pip.svg") for n in names) and any(n.endswith("/rig.json") for n in names)
    assert not any(n.endswith("/checkpoint.pt") for n in names)  # offered apart (optional)
    published = sorted((server.workdir / "gradio" / "out").glob("*/animation.gif"))
    assert published and all(len(p.parent.name) >= 32 for p in published)  # 24 random bytes
    r = fetch(server, str(published[-1]))
    assert r.status_code == 200 and r.content == Path(gif).read_bytes()
    assert r.headers["content-disposition"].startswith("attachment")
    assert r.headers["x-content-type-options"] == "nosniff" and "sandbox" in r.headers["content-security-policy"]


def test_a_sessions_files_cannot_be_fetched_without_it(server: UIServer, tmp_path: Path) -> None:
    clip = tmp_path / "pip.svg"
    shutil.copyfile(PIP, clip)
    animate(server, tmp_path, clip)
    files = [p for p in (server.workdir / "sessions").rglob("*") if p.is_file()]
    assert any(p.name == "run_001.zip" for p in files) and any(p.name == "checkpoint.pt" for p in files)
    for p in files:  # even knowing every path (as a shared zip once told), nothing opens
        for path in (str(p), str(p.relative_to(server.workdir)), "../" + str(p.relative_to(server.workdir))):
            assert fetch(server, path).status_code in (403, 404), path
    assert fetch(server, "https://example.org/").status_code == 404  # no fetch on someone's behalf
    assert httpx.get(server.url + "gradio_api/proxy=https://example.org/", timeout=30).status_code == 404


def test_prompt_only_animate_is_refused_at_once_and_fetches_nothing(server: UIServer, tmp_path: Path,
                                                                   trap: ProxyTrap) -> None:
    clip = tmp_path / "pip.svg"
    shutil.copyfile(PIP, clip)
    c = client(server, tmp_path / "downloads")
    start = time.monotonic()
    with pytest.raises(Exception, match="flexiclip: error: text-to-video model not available"):
        c.predict(gradio_client.handle_file(str(clip)), "", "a man dancing", 4, 48, 1, 0, api_name="/animate")
    assert time.monotonic() - start < 5.0
    assert trap.hits == []  # no outbound connection so far, from any test of this module


def test_an_8192_square_png_is_refused_with_bounded_memory(server: UIServer, tmp_path: Path) -> None:
    big = tmp_path / "big.png"
    Image.new("1", (8192, 8192), 1).save(big)  # a few KB on disk, 67 M pixels
    with pytest.raises(Exception, match="flexiclip: error: big.png has 67,108,864 pixels"):
        animate(server, tmp_path, big)
    assert server.peak_memory_bytes() < 4 * 1024**3
    assert not list(server.workdir.rglob("big.png"))  # the refused upload is gone
    assert server.alive()


@pytest.mark.parametrize(("field", "value", "message"), [
    ("seed", 2**70, "seed must be between 0 and 4294967295"),
    ("seed", 1e300, "seed must be between 0 and 4294967295"),
    ("seed", -1, "seed must be between"),
    ("frames", None, "frames must be a whole number, got None"),
    ("steps", 10**9, "steps must be between"),
])
def test_type_and_range_errors_are_one_line_and_leave_nothing(server: UIServer, tmp_path: Path, field: str,
                                                              value: object, message: str) -> None:
    clip = tmp_path / "pip.svg"
    shutil.copyfile(PIP, clip)
    def written() -> list[Path]:
        return sorted(p for p in (server.workdir / "sessions").rglob("*")
                      if "runs" in p.parts or "keyframes" in p.name)

    before = written()
    with pytest.raises(Exception, match=f"flexiclip: error: {message}"):
        animate(server, tmp_path, clip, **{field: value})
    assert written() == before  # no run folder, no keyframes file, no run number used


def test_one_upload_request_is_bounded_in_total(server: UIServer) -> None:
    part = b"x" * (8 * 1000 * 1000)  # each under the 20 MB file limit, 24 MB together
    r = httpx.post(server.url + "gradio_api/upload",
                   files=[("files", (f"f{i}.json", part, "application/json")) for i in range(3)], timeout=60)
    assert r.status_code == 413
    r = httpx.post(server.url + "gradio_api/upload", timeout=60, headers={"content-type": "multipart/form-data"},
                   content=(b for b in (b"--x\r\n", b"x" * 100)))  # no length stated (chunked)
    assert r.status_code == 411
    assert not list(server.workdir.rglob("f0.json"))


def test_browser_never_runs_an_uploaded_page(server: UIServer, tmp_path: Path) -> None:
    sync_api = pytest.importorskip("playwright.sync_api")
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (.ci/run installs Debian's chromium)")
    paths = [upload(server, "x.html", HTML), upload(server, "evil.svg", SCRIPT_SVG)]
    dialogs: list[str] = []
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--headless", "--no-sandbox", "--disable-gpu"])
        try:
            page = browser.new_page()
            page.on("dialog", lambda d: (dialogs.append(d.message), d.dismiss()))
            for path in paths:
                response = page.goto(server.url + "gradio_api/file=" + path)
                assert response is not None and response.status == 404
                assert page.title() != "pwned" and "alert" not in page.content()
            # the app itself still loads and shows its page
            page.goto(server.url)
            page.wait_for_selector("#load", timeout=60_000)
        finally:
            browser.close()
    assert dialogs == []


def test_auth_asks_for_the_login(tmp_path: Path) -> None:
    srv = UIServer(tmp_path / "workdir", extra=["--auth", "ann:s3cret"])
    try:
        assert httpx.get(srv.url + "config", timeout=30).status_code == 401
        with pytest.raises(Exception):  # noqa: B017 - gradio_client's own error for a refused login
            gradio_client.Client(srv.url, verbose=False, auth=("ann", "wrong"))
        c = gradio_client.Client(srv.url, verbose=False, auth=("ann", "s3cret"))
        assert "/animate" in c.view_api(return_format="dict", print_info=False)["named_endpoints"]
    finally:
        srv.stop()
    assert "flexiclip: warning" not in srv.log.read_text()  # loopback: no exposure warning

