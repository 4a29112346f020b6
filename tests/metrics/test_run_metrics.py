"""compute_run_metrics on small fake run folders."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from flexiclip.errors import InputError
from flexiclip.metrics import compute_run_metrics, write_metrics_json
from flexiclip.runs.layout import is_run_dir

from tests._support.meshes import square_mesh

REST, FACES = square_mesh(8.0)


def write_run(
    run: Path,
    grey: tuple[int, ...] | list[int] | None = (10, 20, 20, 50),
    meshes: bool = True,
    config: str | None = "prompt: a square that pulses\nframes: 4\n",
) -> Path:
    """A 4-frame run: keypoints at 3-4-5 velocity, frame 1 mesh scaled 2×."""
    run.mkdir(parents=True, exist_ok=True)
    t = np.arange(4.0)[:, None, None]
    keypoints = np.array([[[5.0, 5.0], [20.0, 10.0]]]) + t * np.array([3.0, 4.0])
    (run / "trajectories.json").write_text(
        json.dumps({"fps": 8, "size": [16, 16], "keypoints": keypoints.tolist()})
    )
    if meshes:
        vertices = np.stack([REST, 2.0 * REST, REST + 1.0, REST])
        np.savez(run / "meshes.npz", vertices=vertices, faces=FACES, rest=REST)
    if grey is not None:
        (run / "frames").mkdir(exist_ok=True)
        for i, g in enumerate(grey):
            frame = Image.fromarray(np.full((16, 16, 3), g, np.uint8))
            frame.save(run / "frames" / f"frame_{i:03d}.png")
            # vector frames beside the PNGs must be ignored
            (run / "frames" / f"frame_{i:03d}.svg").write_text("<svg/>")
    if config is not None:
        (run / "config.yaml").write_text(config)
    return run


def test_animation_metrics_from_run_folder(tmp_path: Path) -> None:
    run = write_run(tmp_path / "run")
    m = compute_run_metrics(run)
    assert m["DS"] == pytest.approx(5.0)  # |(3, 4)|
    assert m["AE"] == pytest.approx(25.0 * (0 + 1 + 4 + 9) / 4)
    assert m["MV"] == pytest.approx(5.0 * math.sqrt(1.25))  # population std of t=0..3 is sqrt(1.25)
    assert m["GD"] == pytest.approx((0 + 100 + 0 + 0) / 4)  # translation is rigid
    assert m["TC"] == pytest.approx((10 + 0 + 30) / 3)
    assert m["CLIP"] is None and m["XCLIP"] is None
    assert set(m["skipped"]) == {"CLIP", "XCLIP"}
    assert m["units"]["GD"] == "%" and m["units"]["AE"] == "px^2"
    assert m["better"]["DS"] == "lower" and m["better"]["MV"] == "higher"
    assert m["inputs"]["frames"] == 4

    path = write_metrics_json(run, m)
    assert path == run / "metrics.json"
    assert json.loads(path.read_text()) == m


def test_missing_parts_are_none_with_reasons(tmp_path: Path) -> None:
    run = write_run(tmp_path / "run", grey=None, meshes=False, config=None)
    m = compute_run_metrics(run)
    assert m["DS"] == pytest.approx(5.0)
    for key in ("GD", "TC", "CLIP", "XCLIP"):
        assert m[key] is None
        assert m["skipped"][key]
    assert "meshes.npz" in m["skipped"]["GD"]
    assert "frame_" in m["skipped"]["TC"]
    assert "DS" not in m["skipped"]
    text = write_metrics_json(run, m).read_text()
    assert '"GD": null' in text


def test_frames_sorted_numerically_and_alpha_over_white(tmp_path: Path) -> None:
    run = write_run(tmp_path / "run", grey=None)
    frames = run / "frames"
    frames.mkdir()
    for name, g in (("frame_1.png", 0), ("frame_10.png", 20), ("frame_2.png", 10)):
        Image.fromarray(np.full((8, 8, 3), g, np.uint8)).save(frames / name)
    # Numeric order 0, 10, 20 -> TC 10; lexicographic (0, 20, 10) would give 15.
    assert compute_run_metrics(run)["TC"] == pytest.approx(10.0)

    for p in frames.iterdir():
        p.unlink()
    Image.fromarray(np.zeros((8, 8, 4), np.uint8)).save(frames / "frame_0.png")  # transparent
    Image.fromarray(np.full((8, 8, 3), 255, np.uint8)).save(frames / "frame_1.png")  # white
    assert compute_run_metrics(run)["TC"] == pytest.approx(0.0)


def test_bitmap_metrics_with_tiny_models(tmp_path: Path) -> None:
    from flexiclip.metrics import ClipIdentity, XClipAlignment, tiny_clip, tiny_xclip

    clip = ClipIdentity(*tiny_clip(seed=0))
    xclip = XClipAlignment(*tiny_xclip(seed=0))
    run = write_run(tmp_path / "run", grey=[90, 90, 90, 90])
    m = compute_run_metrics(run, clip=clip, xclip=xclip)
    assert m["CLIP"] == pytest.approx(1.0, abs=1e-5)  # every frame equals frame 0
    assert m["inputs"]["reference"] == "frame_000.png"
    assert m["inputs"]["prompt"] == "a square that pulses"
    assert -1.0 <= m["XCLIP"] <= 1.0
    assert m["skipped"] == {}
    direct = xclip(np.full((4, 16, 16, 3), 90, np.uint8), "a square that pulses")
    assert m["XCLIP"] == pytest.approx(direct, abs=1e-6)

    # rest.png, when present, is the reference; an explicit prompt wins over config.yaml.
    rgb = np.zeros((16, 16, 3), np.uint8)
    rgb[:, :8] = (250, 30, 30)
    Image.fromarray(rgb).save(run / "rest.png")
    m2 = compute_run_metrics(run, clip=clip, xclip=xclip, prompt="a red cat")
    assert m2["inputs"]["reference"] == "rest.png"
    assert m2["CLIP"] < 1.0 - 1e-4
    assert m2["inputs"]["prompt"] == "a red cat"


def test_prompt_in_nested_config_and_missing_prompt(tmp_path: Path) -> None:
    from flexiclip.metrics import XClipAlignment, tiny_xclip

    xclip = XClipAlignment(*tiny_xclip(seed=0))
    nested = write_run(tmp_path / "a", config="guidance:\n  kind: sds\n  prompt: a bat flapping\n")
    assert compute_run_metrics(nested, xclip=xclip)["inputs"]["prompt"] == "a bat flapping"
    bare = write_run(tmp_path / "b", config="steps: 10\n")
    m = compute_run_metrics(bare, xclip=xclip)
    assert m["XCLIP"] is None and "prompt" in m["skipped"]["XCLIP"]


def test_not_a_run_folder(tmp_path: Path) -> None:
    assert not is_run_dir(tmp_path)
    assert not is_run_dir(tmp_path / "absent")
    message = r"is not a FlexiClip run folder \(missing trajectories.json\)"
    with pytest.raises(InputError, match=message):
        compute_run_metrics(tmp_path)
    with pytest.raises(InputError, match="not a FlexiClip run folder"):
        write_metrics_json(tmp_path, {})
    assert not (tmp_path / "metrics.json").exists()
    run = write_run(tmp_path / "run")
    assert is_run_dir(run)


def test_broken_trajectories(tmp_path: Path) -> None:
    run = write_run(tmp_path / "run")
    (run / "trajectories.json").write_text("{not json")
    with pytest.raises(InputError, match="not readable JSON"):
        compute_run_metrics(run)
    (run / "trajectories.json").write_text(json.dumps({"fps": 8, "keypoints": [[1, 2, 3]]}))
    m = compute_run_metrics(run)
    assert m["DS"] is None and "(N, M, 2)" in m["skipped"]["DS"]
    assert m["GD"] == pytest.approx(25.0)
