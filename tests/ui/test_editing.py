"""The web app's editing logic, without a server: rig edits, pose editor, session folders, runs."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

from flexiclip.errors import InputError, ModelNotFoundError, RigError
from flexiclip.guidance.keyframes import interpolate_poses, load_keyframes
from flexiclip.rig.rig import Layer, Rig
from flexiclip.ui import rig_edits
from flexiclip.ui.handlers import Actions, bundled_examples
from flexiclip.ui.pose_editor import PoseEditor
from flexiclip.ui.previews import PREVIEW_SCALE
from flexiclip.ui.runs import RunCancelled, Runner, check_limits
from flexiclip.ui.workdir import Workdir, safe_file_name

from tests._support.cliparts import EXAMPLES, skeleton_components

PIP = EXAMPLES / "pip.svg"
HOSTILE = ('<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY a "aaaaaaaa"><!ENTITY b "&a;&a;&a;&a;">]>'
           '<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"><text>&b;</text></svg>')


def chain_rig() -> Rig:
    """0 - 1 - 2 - 3 along x, two layers sharing keypoint 1."""
    kp = np.array([[10.0, 50.0], [30.0, 50.0], [50.0, 50.0], [70.0, 50.0]])
    return Rig(kp, np.array([[0, 1], [1, 2], [2, 3]]), [Layer("a", [0], [0, 1]), Layer("b", [1], [1, 2, 3])])


def test_rig_edits_move_add_remove_keep_a_connected_skeleton() -> None:
    rig = chain_rig()
    assert rig_edits.nearest_keypoint(rig.keypoints, (31, 52)) == 1
    assert rig_edits.nearest_keypoint(rig.keypoints, (30, 90)) is None  # beyond the pick radius
    moved = rig_edits.move_keypoint(rig, 2, (55, 40))
    assert moved.keypoints[2].tolist() == [55, 40] and rig.keypoints[2].tolist() == [50, 50]
    added = rig_edits.add_keypoint(rig, (72, 70))
    assert added.num_keypoints == 5 and [3, 4] in added.edges.tolist() and 4 in added.layers[1].keypoint_ids
    removed = rig_edits.remove_keypoint(rig, 1)  # the middle joint, shared by both layers
    assert removed.num_keypoints == 3 and skeleton_components(3, removed.edges) == 1
    assert removed.keypoints.tolist() == [[10, 50], [50, 50], [70, 50]]
    assert removed.layers[0].keypoint_ids == [0] and removed.layers[1].keypoint_ids == [1, 2]
    with pytest.raises(RigError):
        rig_edits.remove_keypoint(Rig(np.array([[1.0, 1.0]]), np.zeros((0, 2), int)), 0)


def test_pose_editor_clicks_make_the_keyframes_the_run_reads(tmp_path: Path) -> None:
    rest = chain_rig().keypoints
    ed = PoseEditor(rest=rest, size=100)
    assert "no keypoint" in ed.click(0.5, (90, 90))
    assert "picked" in ed.click(0.5, (71, 49))
    assert "moved" in ed.click(0.5, (70, 20))
    assert ed.rows() == [[0.0, "rest (the loop starts and ends here)"], [0.5, "3: (+0, -30)"]]
    path = ed.save(tmp_path / "k.json")
    times, poses, loop = load_keyframes(path, rest, 100)
    # a looping clip starts at rest, reaches the key pose at t = 0.5 and comes back
    assert loop and times.tolist() == [0.0, 0.5]
    frames = interpolate_poses(times, poses, 4, loop)  # one period of 4 frames: frame 4 would be frame 0
    np.testing.assert_allclose(frames[0], rest)
    np.testing.assert_allclose(frames[2][3], [70, 20])
    np.testing.assert_allclose(frames[3], frames[1], atol=1e-9)  # on its way back, no hold at the seam
    # the run's size rescales the offsets; reloading gives back the same keys
    again = PoseEditor(rest=rest, size=100)
    assert "2 key poses" in again.load(path)  # the rest key at t = 0 and the edited one
    assert again.keys[0.5] == {3: (0.0, -30.0)}
    assert "deleted" in again.delete_key(0.5) and 0.5 not in again.keys
    ed.drop_keypoint(2)  # a rig removal shifts the indices of later keypoints
    assert ed.keys[0.5] == {2: (0.0, -30.0)}


def test_workdir_sessions_names_and_upload_limit(tmp_path: Path) -> None:
    wd = Workdir(tmp_path / "wd", max_upload_bytes=1000)
    a, b = wd.session("hash-a"), wd.session("../../etc")
    assert a is wd.session("hash-a") and a.folder != b.folder
    for s in (a, b):
        assert s.folder.parent == wd.root / "sessions"
    assert safe_file_name("../../x y.svg") == "x_y.svg" and safe_file_name("...") == "upload"
    small, big = tmp_path / "s.svg", tmp_path / "big.svg"
    small.write_bytes(b"<svg/>")
    big.write_bytes(b" " * 1001)
    assert a.import_upload(small, wd.max_upload_bytes).parent == a.folder / "inputs"
    with pytest.raises(InputError, match="limited to"):
        a.import_upload(big, wd.max_upload_bytes)
    cached = wd.gradio_cache / "abc" / "s.svg"  # where Gradio keeps an upload
    cached.parent.mkdir(parents=True)
    cached.write_bytes(b"<svg/>")
    with pytest.raises(InputError, match="unsupported"):  # a refused upload is deleted ...
        a.import_upload(cached, wd.max_upload_bytes, kinds=(".json",))
    assert not cached.exists()
    with pytest.raises(InputError, match="unsupported"):  # ... but only inside the work folder
        a.import_upload(small, wd.max_upload_bytes, kinds=(".json",))
    assert small.exists()
    first = a.new_run_folder()
    assert first.name == "run_001" and a.new_run_folder() == first  # a number is used once its folder exists
    first.mkdir()
    assert a.new_run_folder().name == "run_002"
    a.remove_run(first)  # a run that did not finish gives its number back
    assert a.new_run_folder().name == "run_001"


def test_check_limits() -> None:
    assert check_limits(6, 64, 3) == (6, 64, 3)
    assert check_limits(6.0, 64, 3) == (6, 64, 3)
    for bad in ((1, 64, 3), (6, 4096, 3), (6, 64, 10**6), (6.5, 64, 3)):
        with pytest.raises(InputError):
            check_limits(*bad)


def test_actions_load_refuse_hostile_then_pose_and_run_then_cancel(tmp_path: Path) -> None:
    wd = Workdir(tmp_path / "wd")
    actions = Actions(wd, Runner())
    sess = wd.session("s")
    hostile = tmp_path / "evil.svg"
    hostile.write_text(HOSTILE)
    shown = actions.load_clipart(sess, str(hostile), None, None)
    assert shown.status.startswith("flexiclip: error:") and "DOCTYPE" in shown.status and "\n" not in shown.status
    assert sess.view is None
    assert "pip" in bundled_examples()
    shown = actions.load_clipart(sess, None, None, "pip")
    assert "keypoints" in shown.status and Path(shown.rig_image).is_file() and Path(shown.pose_image).is_file()
    kp = sess.view.rig.keypoints
    actions.pose_click(sess, 0.5, [kp[8, 0] * PREVIEW_SCALE, kp[8, 1] * PREVIEW_SCALE])
    shown = actions.pose_click(sess, 0.5, [kp[8, 0] * PREVIEW_SCALE, (kp[8, 1] - 40) * PREVIEW_SCALE])
    assert shown.keys == [[0.0, "rest (the loop starts and ends here)"], [0.5, "8: (+0, -40)"]]
    lines: list[str] = []
    files = actions.animate(sess, "Key poses", "", 1, 1, "", "", 4, 32, 2, 0, lambda t, f: lines.append(t))
    assert files.gif.is_file() and files.zip.is_file()
    assert any(x.startswith("running run_001: step 2 of at most 2") for x in lines)
    assert files.lottie is not None and files.lottie in files.downloads()  # Lottie offered when written
    # the run folder keeps the key poses it used (at the run's 32 px canvas)
    times, poses, _ = load_keyframes(files.folder / "keyframes.json", kp * 32 / 256, 32)
    pose = poses[list(times).index(0.5)]
    np.testing.assert_allclose(pose[8], (kp[8] + [0, -40]) * 32 / 256, atol=1e-6)
    np.testing.assert_allclose(np.delete(pose, 8, 0), np.delete(kp, 8, 0) * 32 / 256, atol=1e-6)
    assert all(p.resolve().is_relative_to(wd.root) for p in (files.folder, files.zip))

    steps_seen: list[str] = []

    def cancel_at_step_1(text: str, fraction: float | None) -> None:
        steps_seen.append(text)
        if text.startswith("running run_002: step 1 "):
            sess.cancel.set()

    with pytest.raises(RunCancelled, match="run_002 cancelled at step 1/5; its folder was removed"):
        actions.animate(sess, "Key poses", "", 1, 1, "", "", 4, 32, 5, 0, cancel_at_step_1)
    assert not any("step 2 " in t for t in steps_seen)  # stopped after the step it was cancelled in
    assert not (sess.folder / "runs" / "run_002").exists()  # and its folder is removed
    assert sess.new_run_folder().name == "run_002"  # its number is free again
    assert (files.folder / "animation.gif").is_file()  # the earlier run is untouched


def test_runner_runs_one_job_at_a_time(tmp_path: Path) -> None:
    wd = Workdir(tmp_path / "wd")
    actions = Actions(wd, Runner())
    spans: dict[str, list[float]] = {}
    errors: list[BaseException] = []

    def job(name: str) -> None:
        import time

        sess = wd.session(name)
        try:
            actions.load_clipart(sess, None, None, "pip")
            sess.editor.keys[0.5] = {0: (5.0, 0.0)}

            def report(text: str, fraction: float | None) -> None:
                if "preparing" in text:  # the first and last reports inside the run lock
                    spans[name] = [time.monotonic()]
                elif "writing the zip" in text:
                    spans[name].append(time.monotonic())

            actions.animate(sess, "Key poses", "", 1, 1, "", "", 3, 32, 2, 0, report)
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=job, args=(n,)) for n in ("a", "b")]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    (a0, a1), (b0, b1) = spans["a"], spans["b"]
    assert a1 <= b0 or b1 <= a0  # the two runs never overlapped


def test_ui_command_without_gradio_says_how_to_install(monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    import sys

    from flexiclip.cli import main

    for var in ("GRADIO_TEMP_DIR", "GRADIO_ANALYTICS_ENABLED", "MPLCONFIGDIR"):
        monkeypatch.delenv(var, raising=False)  # restored after the test
    monkeypatch.setitem(sys.modules, "gradio", None)  # makes `import gradio` fail
    assert main(["ui", "--workdir", str(tmp_path / "wd"), "--threads", "1"]) == 2
    assert capsys.readouterr().err == 'flexiclip: error: the web app needs Gradio: pip install "flexiclip[ui]"\n'


def test_every_bundled_example_loads_with_its_own_rig(tmp_path: Path) -> None:
    wd = Workdir(tmp_path / "wd")
    actions = Actions(wd, Runner())
    sess = wd.session("s")
    examples = bundled_examples()
    assert "pip" in examples
    for label, path in examples.items():
        shown = actions.load_clipart(sess, None, None, label)
        assert not shown.status.startswith("flexiclip: error"), shown.status
        beside = path.with_name(f"{path.stem}_rig.json")
        if beside.exists():
            assert "(json rig)" in shown.status or "(aniclipart rig)" in shown.status, shown.status


def test_prompt_without_a_model_is_one_clear_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    wd = Workdir(tmp_path / "wd")
    actions = Actions(wd, Runner(), model=str(tmp_path / "no-such-model"))
    sess = wd.session("s")
    actions.load_clipart(sess, None, None, "pip")
    with pytest.raises(ModelNotFoundError) as err:
        actions.animate(sess, "Text prompt", "", 1, 1, "a boy jumping", "", 4, 32, 2, 0, lambda t, f: None)
    assert "not available" in str(err.value) and "\n" not in str(err.value)
    assert not list((sess.folder / "runs").glob("run_*/animation.gif"))


def test_rig_clicks_edit_the_rig_the_run_uses(tmp_path: Path) -> None:
    from flexiclip.rig.rig_json import load_rig_json

    wd = Workdir(tmp_path / "wd")
    actions = Actions(wd, Runner())
    sess = wd.session("s")
    actions.load_clipart(sess, None, None, "pip")
    kp = sess.view.rig.keypoints.copy()
    m = len(kp)
    s = PREVIEW_SCALE
    assert "picked" in actions.rig_click(sess, "Move keypoint", [kp[8, 0] * s, kp[8, 1] * s], 0.5).status
    shown = actions.rig_click(sess, "Move keypoint", [(kp[8, 0] + 3) * s, (kp[8, 1] - 2) * s], 0.5)
    assert "keypoint 8 moved" in shown.status
    np.testing.assert_allclose(sess.view.rig.keypoints[8], kp[8] + [3, -2])
    np.testing.assert_allclose(load_rig_json(sess.folder / "rig.json", 256).keypoints[8], kp[8] + [3, -2])
    sess.editor.keys[0.5] = {m - 1: (4.0, 0.0)}
    shown = actions.rig_click(sess, "Remove keypoint", [kp[0, 0] * s, kp[0, 1] * s], 0.5)
    assert "keypoint 0 removed" in shown.status and sess.view.rig.num_keypoints == m - 1
    assert sess.editor.keys[0.5] == {m - 2: (4.0, 0.0)}  # the key follows its keypoint's new index
    assert len(sess.editor.rest) == m - 1


def test_unreadable_raster_upload_is_one_line(tmp_path: Path) -> None:
    wd = Workdir(tmp_path / "wd")
    actions = Actions(wd, Runner())
    fake = tmp_path / "photo.png"
    fake.write_bytes(b"not a png at all")
    shown = actions.load_clipart(wd.session("s"), str(fake), None, None)
    assert shown.status.startswith("flexiclip: error:") and "\n" not in shown.status


def test_builtin_motion_source_builds_keyframes_through_the_presets_interface(tmp_path: Path) -> None:
    """The real :mod:`flexiclip.motion.presets`: the page offers its motions, writes the keyframes it
    builds (on the editing canvas), and the run reaches them at the run's size."""
    from flexiclip.guidance.keyframes import parse_keyframes
    from flexiclip.motion.presets import available_motions, build_keyframes
    from flexiclip.ui.motion_sources import builtin_motions
    from flexiclip.ui.previews import EDIT_SIZE

    assert builtin_motions() == available_motions() and "sway" in builtin_motions()
    wd = Workdir(tmp_path / "wd")
    actions = Actions(wd, Runner())
    sess = wd.session("s")
    actions.load_clipart(sess, None, None, "pip")
    with pytest.raises(InputError, match="unknown motion 'spin'"):
        actions.animate(sess, "Built-in motion", "spin", 1, 1, "", "", 4, 32, 1, 0, lambda t, f: None)
    files = actions.animate(sess, "Built-in motion", "sway", 2.0, 0.5, "", "", 4, 32, 1, 0, lambda t, f: None)
    kp = sess.view.rig.keypoints
    doc = build_keyframes("sway", sess.view.rig, frames=4, cycles=2.0, amplitude=0.5, size=EDIT_SIZE)
    want_times, want_poses, _ = parse_keyframes(doc, kp, EDIT_SIZE)
    assert len(want_times) >= 3 and np.abs(want_poses - kp).max() > 1.0  # two sways of the real preset
    times, poses, _ = load_keyframes(files.folder / "keyframes.json", kp * 32 / EDIT_SIZE, 32)
    np.testing.assert_allclose(times, want_times, atol=1e-9)
    np.testing.assert_allclose(poses, want_poses * 32 / EDIT_SIZE, atol=1e-6)
    assert files.gif.is_file()


def test_saved_key_poses_are_exactly_the_rows_shown(tmp_path: Path) -> None:
    rest = chain_rig().keypoints
    for loop in (True, False):
        ed = PoseEditor(rest=rest, size=100, loop=loop)
        ed.keys = {0.5: {3: (0.0, -30.0)}, 0.75: {1: (2.0, 0.0)}}
        path = ed.save(tmp_path / f"k{loop}.json")
        times, _, _ = load_keyframes(path, rest, 100)
        assert times.tolist() == [row[0] for row in ed.rows()]  # no pose the table does not show
        again = PoseEditor(rest=rest, size=100)
        again.load(path)
        assert [row[0] for row in again.rows()] == [row[0] for row in ed.rows()]  # and no extra row on loading
