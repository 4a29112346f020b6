"""Motion files, bundled clips, the offline prompt and the new outputs of the web app, without a server."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from flexiclip.errors import InputError
from flexiclip.mocap.prompt_match import fitting_library, match_prompt
from flexiclip.ui.handlers import Actions
from flexiclip.ui.motion_files import MAX_OPENPOSE_FILES, import_motion, is_keyframes_file
from flexiclip.ui.outputs import RunOutputs
from flexiclip.ui.runs import Runner
from flexiclip.ui.workdir import Workdir

from tests._support.mocap import arm_swing_poses, bvh_clip, frontal_points, write_bvh, write_coco, write_mediapipe
from tests._support.mocap import write_openpose

MB = 1_000_000


@pytest.fixture(scope="module")
def clip3d(tmp_path_factory: pytest.TempPathFactory):
    return bvh_clip(write_bvh(tmp_path_factory.mktemp("bvh") / "swing.bvh", arm_swing_poses(12)))


def _session(tmp_path: Path, model: str = ""):
    wd = Workdir(tmp_path / "wd")
    actions = Actions(wd, Runner(), model=model)
    sess = wd.session("s")
    assert not actions.load_clipart(sess, None, None, "pip").status.startswith("flexiclip: error")
    return wd, actions, sess


def test_every_motion_file_kind_is_read_into_the_sessions_folder(tmp_path: Path, clip3d) -> None:
    wd = Workdir(tmp_path / "wd")
    sess = wd.session("s")
    bvh = write_bvh(tmp_path / "swing.bvh", arm_swing_poses(12))
    frames = sorted(write_openpose(tmp_path / "op", frontal_points(clip3d, "body_25")).glob("*.json"))
    archive = tmp_path / "op.zip"
    with zipfile.ZipFile(archive, "w") as zf:
        for p in frames:
            zf.write(p, f"op/{p.name}")
    coco = write_coco(tmp_path / "coco.json", frontal_points(clip3d, "coco_17"))
    mp = write_mediapipe(tmp_path / "mp.json", frontal_points(clip3d, "mediapipe_33"), 640.0, 800.0)
    cases = [([bvh], "bvh"), ([archive], "openpose"), (frames, "openpose"), ([coco], "coco"), ([mp], "mediapipe")]
    for uploads, source in cases:
        got = import_motion(sess, [str(p) for p in uploads], 20 * MB)
        assert got.clip.source == source and got.clip.frames == 12, (uploads[0].name, got.describe())
        assert sess.inputs / "motion" in got.path.parents or got.path.parent == sess.inputs / "motion"
        assert "12 frames" in got.describe()
    assert not is_keyframes_file(coco) and not is_keyframes_file(bvh)


def _hostile(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    """Name → (file, what its one-line refusal says)."""
    out: dict[str, tuple[Path, str]] = {}

    def put(name: str, data: bytes | str, says: str) -> None:
        path = tmp_path / name
        path.write_bytes(data if isinstance(data, bytes) else data.encode())
        out[name] = (path, says)

    put("garbage.bvh", "HIERARCHY\nROOT Hips\n{ OFFSET 0 0 0 CHANNELS 99999999", "garbage.bvh")
    put("frames.bvh", "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
        "End Site\n{\nOFFSET 0 1 0\n}\n}\nMOTION\nFrames: 900000000\nFrame Time: 0.03\n0 0 0\n", "frames")
    put("deep.json", "[" * 100_000 + "]" * 100_000, "deep.json")
    put("nan.json", '{"frames": [{"landmarks": [[NaN, 1, 0, 1]]}]}', "nan.json")
    put("notzip.zip", b"PK\x03\x04 this is no zip", "not a readable zip")
    empty = tmp_path / "empty.zip"
    with zipfile.ZipFile(empty, "w") as zf:
        zf.writestr("readme.txt", "no frames here")
    out["empty.zip"] = (empty, "no .json files")
    many = tmp_path / "many.zip"
    with zipfile.ZipFile(many, "w") as zf:
        for i in range(MAX_OPENPOSE_FILES + 1):
            zf.writestr(f"f_{i:05d}_keypoints.json", "{}")
    out["many.zip"] = (many, f"at most {MAX_OPENPOSE_FILES}")
    bomb = tmp_path / "bomb.zip"
    with zipfile.ZipFile(bomb, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("a_keypoints.json", b" " * (30 * MB))  # 30 MB from a few KB
    out["bomb.zip"] = (bomb, "unpacks to")
    put("evil.exe", b"MZ", "unsupported motion file type")
    return out


def test_hostile_motion_files_are_refused_in_one_line_and_not_kept(tmp_path: Path) -> None:
    wd = Workdir(tmp_path / "wd")
    sess = wd.session("s")
    actions = Actions(wd, Runner())
    for name, (path, says) in _hostile(tmp_path).items():
        with pytest.raises(InputError) as err:
            import_motion(sess, [str(path)], 20 * MB)
        line = actions.error(err.value)
        assert line.startswith("flexiclip: error: ") and says in line and "\n" not in line, (name, line)
        assert str(wd.root) not in line and not (sess.inputs / "motion").exists(), name
    slip = tmp_path / "slip.zip"  # names climbing out of the folder land inside it, flattened
    with zipfile.ZipFile(slip, "w") as zf:
        zf.writestr("../../../../tmp/evil_keypoints.json", json.dumps({"people": []}))
    with pytest.raises(InputError):
        import_motion(sess, [str(slip)], 20 * MB)
    assert not list(tmp_path.rglob("evil_keypoints.json"))


def test_a_motion_file_run_retargets_it_and_writes_every_chosen_output(tmp_path: Path) -> None:
    from flexiclip.export.telegram import validate_tgs

    wd, actions, sess = _session(tmp_path)
    sess.motion = import_motion(sess, [str(write_bvh(tmp_path / "swing.bvh", arm_swing_poses(12)))], 20 * MB)
    with pytest.raises(InputError, match="Background"):  # checked before a run folder is made
        actions.animate(sess, "Motion file", "", 1, 1, "", "", 4, 32, 1, 0, lambda t, f: None,
                        out=RunOutputs(background="plaid"))
    assert not (sess.folder / "runs").exists() or not list((sess.folder / "runs").iterdir())
    out = RunOutputs(background="#336699", fit=True, spritesheet=True, telegram=True, motion_range="0:0.3")
    files = actions.animate(sess, "Motion file", "", 1, 1, "", "", 4, 32, 1, 0, lambda t, f: None, out=out)
    run = files.folder
    assert (run / "retarget.json").is_file() and (run / "keyframes.json").is_file()
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    assert cfg["motion"] is None and cfg["guidance"] == "keyframes" and cfg["keyframes"] == "keyframes.json"
    assert cfg["background"] == "#336699" and cfg["fit"] is True
    assert str(tmp_path) not in (run / "config.yaml").read_text()  # no path of this server
    with Image.open(files.webp) as im:
        assert im.format == "WEBP" and im.n_frames == 4 and im.mode == "RGBA"
    with Image.open(files.gif) as im:  # the background: opaque GIF frames of that colour in a corner
        corner = np.array(im.convert("RGB").getpixel((0, 0)))
        assert np.abs(corner - [0x33, 0x66, 0x99]).max() <= 3  # the GIF palette's nearest colour
    atlas = next(p for p in files.sheet if p.suffix == ".png")
    with Image.open(atlas) as im:
        assert im.width >= 32 * 2 and im.mode == "RGBA"
    tgs = next(p for p in files.stickers if p.suffix == ".tgs")
    assert validate_tgs(tgs.read_bytes()) == []
    shown = {p.name for p in files.downloads()}
    assert {"animation.webp", "animation_sheet.png", "animation.tgs", "animation_sticker.webm"} <= shown
    with zipfile.ZipFile(files.zip) as zf:
        assert f"{run.name}/animation_sheet.png" in zf.namelist()


def test_a_bundled_clip_and_the_offline_prompts_choice(tmp_path: Path) -> None:
    wd, actions, sess = _session(tmp_path)
    with pytest.raises(InputError, match="Body part"):
        actions.animate(sess, "Built-in motion", "wave_hello", 1, 1, "", "", 4, 32, 1, 0, lambda t, f: None,
                        part="left arm")
    files = actions.animate(sess, "Built-in motion", "wave_hello", 1, 1, "", "", 4, 32, 1, 0, lambda t, f: None)
    assert (files.folder / "retarget.json").is_file() and files.note == ""
    prompt = "a boxer throws a punch"
    want, _ = match_prompt(prompt, fitting_library(sess.view.body))
    lines: list[str] = []
    files = actions.animate(sess, "Text prompt", "", 1, 1, prompt, "", 4, 32, 1, 0, lambda t, f: lines.append(t))
    assert want == "punch" and "picks the motion 'punch' (matched 'punch'" in files.note
    assert any("picks the motion 'punch'" in line for line in lines)  # said while it runs, too
    times = json.loads((files.folder / "keyframes.json").read_text())["keyframes"]
    assert len(times) >= 2 and np.isfinite([k["t"] for k in times]).all()
