"""The web app's bounds, without a server: limits, model choice, file guard, sessions' lifetime, exposure."""

from __future__ import annotations

import json
import shutil
import threading
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from flexiclip.errors import FlexiClipError, InputError, ModelNotFoundError
from flexiclip.guidance.sds.components import COMPONENTS
from flexiclip.ui import limits as lim
from flexiclip.ui.guard import FileGuard
from flexiclip.ui.handlers import Actions
from flexiclip.ui.models import ModelPolicy
from flexiclip.ui.runs import Runner, check_limits
from flexiclip.ui.server import exposure_warning, is_loopback, parse_auth
from flexiclip.ui.workdir import Workdir, safe_file_name

from tests._support.cliparts import EXAMPLES


def test_numbers_are_whole_and_in_range_with_one_line_errors() -> None:
    assert check_limits(6, 64, 3, 0) == (6, 64, 3) and check_limits(6.0, 64.0, 3, 2**32 - 1) == (6, 64, 3)
    for args, message in (((6, 64, 3, 2**70), "seed must be between 0 and 4294967295"),
                          ((6, 64, 3, 1e300), "seed must be between"), ((6, 64, 3, float("nan")), "seed must be"),
                          ((None, 64, 3, 0), "frames must be a whole number, got None"),
                          ((6, "64", 3, 0), "size must be a whole number"), ((6, 64, True, 0), "steps must be"),
                          ((6, 64, float("inf"), 0), "steps must be a whole number")):
        with pytest.raises(InputError, match=message):
            check_limits(*args)
    with pytest.raises(InputError, match="at most"):
        lim.check_work(64, 512, 2000, lim.WebLimits())
    lim.check_work(24, 256, 300, lim.WebLimits())  # the page's defaults pass
    with pytest.raises(InputError, match="amplitude must be a number"):
        lim.number("amplitude", None, 0, 4)


def test_long_names_keep_their_extension() -> None:
    name = safe_file_name("a" * 200 + ".svg")
    assert name.endswith(".svg") and len(name) == 80
    assert safe_file_name("../../x y.svg") == "x_y.svg" and safe_file_name("...") == "upload"
    assert safe_file_name(".svg") == "svg"


def test_file_checks_refuse_before_any_decode_or_mesh(tmp_path: Path) -> None:
    limits = lim.WebLimits(max_pixels=1000 * 1000, max_keypoints=8, max_key_poses=4)
    big = tmp_path / "big.png"
    Image.new("1", (2000, 1000)).save(big)
    with pytest.raises(InputError, match="2,000,000 pixels; this server takes images up to 1,000,000"):
        lim.check_clipart_file(big, limits)
    rig = tmp_path / "rig.json"
    rig.write_text(json.dumps({"format": "flexiclip-rig", "keypoints": [[1, 2]] * 10_000, "edges": []}))
    with pytest.raises(InputError, match="10000 keypoints; this server takes rigs of up to 8"):
        lim.check_rig_file(rig, limits)
    keys = tmp_path / "k.json"
    keys.write_text(json.dumps({"keyframes": [{"t": i / 10, "offsets": {}} for i in range(10)]}))
    with pytest.raises(InputError, match="10 key poses; this server takes up to 4"):
        lim.check_keyframes_file(keys, limits)
    assert lim.load_estimate(big) > 40 * 2_000_000


def test_load_gate_bounds_loads_and_their_memory() -> None:
    gate = lim.LoadGate(lim.WebLimits(max_loads=2, load_memory_bytes=1000))
    with pytest.raises(InputError, match="would take about"):
        with gate.admit(2000):
            pass
    with gate.admit(400), gate.admit(400):
        with pytest.raises(lim.ServerBusy):  # a third load, or one over the memory left, waits its turn
            with gate.admit(1):
                pass
    inside = threading.Event()
    with gate.admit(900):
        inside.set()
    with gate.admit(900):  # all released again
        pass
    assert inside.is_set()


def _model_folder(root: Path, name: str, complete: bool = True) -> Path:
    folder = root / name
    for part in COMPONENTS if complete else COMPONENTS[:2]:
        (folder / part).mkdir(parents=True)
    return folder


def test_model_box_takes_only_model_folders_of_the_models_dir_with_one_message(tmp_path: Path) -> None:
    models = tmp_path / "models"
    good = _model_folder(models, "zeroscope")
    _model_folder(models, "half", complete=False)
    (tmp_path / "outside").mkdir()
    policy = ModelPolicy(default="tiny-random", models_dir=models).check_default()
    assert policy.resolve("") == "tiny-random" and policy.resolve("zeroscope") == str(good.resolve())
    messages = set()
    for typed in ("missing", "half", "../outside", str(tmp_path / "outside"), "/etc", "org/some-hub-model",
                  "zeroscope/unet"):
        with pytest.raises(ModelNotFoundError) as err:
            policy.resolve(typed)
        messages.add(str(err.value).replace(repr(typed[:60]), "NAME"))
    assert len(messages) == 1  # missing, invalid and outside folders all read the same
    assert "zeroscope" in policy.note("zeroscope") and "NAME" not in policy.note("/etc")
    offline = ModelPolicy(default=str(tmp_path / "no-such-model")).check_default()
    with pytest.raises(ModelNotFoundError, match="text prompts are off on this server"):
        offline.resolve("")
    assert str(tmp_path) not in offline.note("")


def test_refused_runs_leave_nothing_and_errors_name_no_server_path(tmp_path: Path) -> None:
    wd = Workdir(tmp_path / "wd")
    actions = Actions(wd, Runner())
    sess = wd.session("s")
    actions.load_clipart(sess, None, None, "pip")
    sess.editor.keys[0.5] = {0: (5.0, 0.0)}
    for args in (("Key poses", "", 1, 1, "", "", None, 32, 2, 0), ("Key poses", "", 1, 1, "", "", 4, 32, 2, 2**70),
                 ("Built-in motion", "sway", None, 1, "", "", 4, 32, 2, 0),
                 ("Text prompt", "", 1, 1, "a cat", "zeroscope", 4, 32, 2, 0),  # a model this server lacks
                 ("Motion file", "", 1, 1, "", "", 4, 32, 2, 0),  # none uploaded
                 ("Key poses", "", 1, 1, "", "", 64, 512, 2000, 0)):
        with pytest.raises(FlexiClipError):
            actions.animate(sess, *args, lambda t, f: None)  # type: ignore[arg-type]
    assert not list((sess.folder / "runs").glob("*")) if (sess.folder / "runs").exists() else True
    assert not list(sess.folder.rglob("*keyframes*"))
    cache = wd.gradio_cache / "abc"  # where Gradio keeps uploads
    cache.mkdir(parents=True)
    broken, clip = cache / "rig.json", cache / "pip.svg"
    broken.write_text("{not json")
    shutil.copyfile(EXAMPLES / "pip.svg", clip)
    shown = actions.load_clipart(sess, str(clip), str(broken), None)
    assert shown.status.startswith("flexiclip: error:") and str(wd.root) not in shown.status
    assert not (sess.inputs / "rig.json").exists() and not broken.exists()  # the refused upload is deleted
    shown = actions.load_clipart(sess, str(EXAMPLES / "pip.svg"), str(tmp_path / "none.json"), None)
    assert (EXAMPLES / "pip.svg").is_file()  # nothing outside the work folder is ever deleted


def test_sessions_publish_only_their_results_and_are_forgotten_when_idle(tmp_path: Path) -> None:
    wd = Workdir(tmp_path / "wd", idle_seconds=60)
    a = wd.session("a")
    f = a.folder / "animation.gif"
    f.write_bytes(b"GIF89a")
    (shown,) = wd.publish(a, "run", [f])
    assert wd.is_published(shown) and not wd.is_published(f) and shown.read_bytes() == b"GIF89a"
    assert not wd.is_published(shown.parent / ".." / shown.parent.name / "x")
    (again,) = wd.publish(a, "run", [f])  # the next run replaces what the slot showed
    assert not shown.exists() and not wd.is_published(shown) and wd.is_published(again)
    a.view = object()
    wd.release("a")  # the tab was closed: memory now
    assert a.view is None and a.folder.is_dir()
    b = wd.session("b")
    b.last_used = a.last_used + 30
    assert wd.expire(now=a.last_used + 61) == ["a"]  # idle: forgotten with its files
    assert not a.folder.exists() and not again.exists() and not wd.is_published(again) and len(wd) == 1
    b.running = True
    assert wd.expire(now=b.last_used + 1e6) == []  # never while its run goes on
    assert wd.scrub(f"{b.folder}/inputs/x.svg: bad") == "inputs/x.svg: bad"


def test_exposure_warning_and_auth() -> None:
    assert all(is_loopback(h) for h in ("127.0.0.1", "127.1.2.3", "::1", "localhost", "[::1]"))
    assert not any(is_loopback(h) for h in ("0.0.0.0", "::", "192.168.1.5", "example.org"))
    assert exposure_warning("127.0.0.1", None) is None
    assert "no password" in (exposure_warning("0.0.0.0", None) or "")
    assert "reverse proxy" in (exposure_warning("0.0.0.0", ("a", "b")) or "")
    assert parse_auth("ann:s3:cret") == ("ann", "s3:cret") and parse_auth(None) is None
    for bad in ("ann", ":x", "ann:"):
        with pytest.raises(InputError, match="USER:PASS"):
            parse_auth(bad)


def test_ui_command_refuses_a_malformed_auth(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from flexiclip.cli import main

    assert main(["ui", "--workdir", str(tmp_path / "wd"), "--auth", "nopassword", "--threads", "1"]) == 2
    assert capsys.readouterr().err == "flexiclip: error: --auth takes USER:PASS (both non-empty)\n"


def test_file_guard_serves_only_published_files_as_attachments() -> None:
    import asyncio

    sent: list[dict] = []
    served: list[str] = []

    async def app(scope, receive, send):
        served.append(scope["path"])
        await send({"type": "http.response.start", "status": 200,
                    "headers": [(b"content-type", b"image/svg+xml"), (b"content-disposition", b"inline")]})
        await send({"type": "http.response.body", "body": b"ok"})

    guard = FileGuard(app, is_published=lambda p: p == "/w/gradio/out/tok/a.gif", max_request_bytes=100)

    def call(path: str, method: str = "GET", headers: list | None = None) -> tuple[int, dict]:
        sent.clear()

        async def receive():
            return {"type": "http.request", "body": b""}

        async def send(message):
            sent.append(message)

        scope = {"type": "http", "path": path, "method": method, "headers": headers or []}
        asyncio.run(guard(scope, receive, send))
        start = sent[0]
        return start["status"], {k.decode(): v.decode() for k, v in start["headers"]}

    status, headers = call("/gradio_api/file=/w/gradio/out/tok/a.gif")
    assert status == 200 and headers["content-disposition"] == 'attachment; filename="a.gif"'
    assert headers["x-content-type-options"] == "nosniff" and "sandbox" in headers["content-security-policy"]
    for path in ("/gradio_api/file=/w/gradio/abc/x.html", "/gradio_api/file=/w/sessions/s/runs/run_001.zip",
                 "/gradio_api/file=https://example.org/", "/gradio_api/proxy=https://example.org/"):
        assert call(path)[0] == 404
    assert call("/gradio_api/upload", "POST", [(b"content-length", b"101")])[0] == 413
    assert call("/gradio_api/upload", "POST")[0] == 411
    assert call("/gradio_api/upload", "POST", [(b"content-length", b"100")])[0] == 200
    assert served == ["/gradio_api/file=/w/gradio/out/tok/a.gif", "/gradio_api/upload"]


def test_status_text_keeps_angle_brackets() -> None:
    pytest.importorskip("gradio")
    from flexiclip.ui.app import plain

    shown = plain("flexiclip: error: script.svg: <script> elements are not supported (use_bomb.svg)")
    assert "&lt;script&gt;" in shown and "<" not in shown and r"use\_bomb" in shown
    assert np.all([c in shown for c in "flexiclip"])


def test_the_work_folder_stays_under_its_cap(tmp_path: Path) -> None:
    wd = Workdir(tmp_path / "wd", max_bytes=10_000)
    old, busy, me = wd.session("old"), wd.session("busy"), wd.session("me")
    for sess, size in ((old, 4000), (busy, 4000), (me, 1000)):
        (sess.folder / "f.bin").write_bytes(b"x" * size)
    old.last_used -= 100
    wd.make_room(me, need=2000)  # 9000 + 2000 > 10 000: the least recently used idle session goes
    assert not old.folder.exists() and busy.folder.exists() and me.folder.exists()
    busy.running = True
    with pytest.raises(InputError, match="work folder is full"):  # a running session is never removed
        wd.make_room(me, need=6000)
    assert busy.folder.exists() and me.folder.exists()
