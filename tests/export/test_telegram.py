"""Telegram stickers: the .tgs fits 64 KB, passes the lottie package's validator and draws the clip;
the video sticker is a VP9 WebM with alpha within 256 KB."""

from __future__ import annotations

import gzip
import json
import shutil
import subprocess
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest

from flexiclip.cli import main
from flexiclip.export.telegram import TGS_MAX_BYTES, VIDEO_MAX_BYTES, tgs_document, validate_tgs

from tests._support.lottie_tools import rlottie_frames


def test_tgs_and_video_sticker_of_a_run(pip_run: Path, tmp_path: Path, capsys) -> None:
    pytest.importorskip("lottie")  # the validator (dev extra)
    run = tmp_path / "run"
    shutil.copytree(pip_run, run)
    assert main(["export", str(run), "--telegram", "--threads", "1"]) == 0
    assert "animation.tgs" in capsys.readouterr().out
    data = (run / "animation.tgs").read_bytes()
    assert len(data) <= TGS_MAX_BYTES
    assert validate_tgs(data) == []
    doc = json.loads(gzip.decompress(data))
    source = json.loads((run / "animation.json").read_text(encoding="utf-8"))
    assert (doc["w"], doc["h"], doc["fr"], doc["tgs"]) == (512, 512, 30, 1)
    assert doc["op"] / doc["fr"] == pytest.approx(source["op"] / source["fr"]) and doc["op"] / doc["fr"] <= 3
    # frame k of the clip is sticker frame 3k, drawn the same (up to rounding and scale)
    n = int(source["op"])
    src = rlottie_frames(json.dumps(source), list(range(n)), 128)
    got = rlottie_frames(json.dumps(doc), [3 * k for k in range(n)], 128)
    assert max(np.abs(a - b).mean() * 255 for a, b in zip(src, got)) < 1.0
    # the video sticker: VP9 with alpha, no audio, 512 px, within 256 KB
    webm = run / "animation_sticker.webm"
    assert webm.stat().st_size <= VIDEO_MAX_BYTES
    probe = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-c:v", "libvpx-vp9", "-i", str(webm)],
                           capture_output=True, text=True)
    assert "vp9" in probe.stderr and "yuva420p" in probe.stderr and "512x512" in probe.stderr
    assert "Audio" not in probe.stderr


def test_a_long_clip_is_played_faster_to_fit_three_seconds() -> None:
    doc = {"v": "5.7.0", "fr": 10, "ip": 0, "op": 50, "w": 100, "h": 100,
           "layers": [{"ty": 4, "ip": 0, "op": 50, "st": 0, "ks": {}, "shapes": [
               {"ty": "gr", "it": [{"ty": "sh", "ks": {"a": 1, "k": [{"t": 0, "s": [1.23456]},
                                                                     {"t": 50, "s": [2.0]}]}}]}]}]}
    out = tgs_document(doc, decimals=2)
    assert out["op"] == 90 and out["fr"] == 30  # 5 s -> 3 s at 30 fps
    inner = out["assets"][-1]["layers"][0]
    assert inner["op"] == pytest.approx(90) and inner["shapes"][0]["it"][0]["ks"]["k"][1]["t"] == pytest.approx(90)
    assert inner["shapes"][0]["it"][0]["ks"]["k"][0]["s"] == [1.23]
    assert out["layers"][0]["ks"]["s"]["k"][:2] == [512.0, 512.0]
