"""Built-in motions: key poses from the skeleton graph, for any rig; `--motion` end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flexiclip.cli import main
from flexiclip.clipart.load import load
from flexiclip.examples import example_path
from flexiclip.errors import InputError
from flexiclip.motion.presets import available_motions, build_keyframes, limb_length, wave_limb
from flexiclip.rig.limb_chains import limb_chains
from flexiclip.rig.rig import Rig

from tests._support.cliparts import SHARED_NAMES

SIZE = 256


def _rigs(shared_dir) -> list[tuple[str, Rig]]:
    rigs = [("pip", load(example_path("pip.svg"), size=SIZE).rig),
            ("pip-auto", load(example_path("pip.svg"), size=SIZE, auto_rig_only=True).rig)]
    if shared_dir.is_dir():
        for name in SHARED_NAMES:
            rigs.append((name, load(shared_dir / name / f"{name}_scaled.svg", size=SIZE).rig))
            rigs.append((f"{name}-auto", load(shared_dir / name / f"{name}_scaled.svg", size=SIZE,
                                              auto_rig_only=True).rig))
    return rigs


def _edge_lengths(points: np.ndarray, edges: np.ndarray) -> np.ndarray:
    return np.linalg.norm(points[..., edges[:, 0], :] - points[..., edges[:, 1], :], axis=-1)


def test_the_agreed_presets_are_listed() -> None:
    motions = available_motions()
    assert {"sway", "jump", "wave", "flap", "nod", "walk"} <= set(motions)
    assert all(isinstance(d, str) and d and "\n" not in d for d in motions.values())


def test_every_preset_on_every_rig_is_finite_in_canvas_and_keeps_limb_lengths() -> None:
    from tests._support.cliparts import SHARED_CLIPARTS

    rigs = _rigs(SHARED_CLIPARTS)
    for name, rig in rigs:
        rest = rig.keypoints
        for motion in available_motions():
            doc = build_keyframes(motion, rig, frames=24, cycles=1.0, amplitude=1.0, size=SIZE)
            poses = np.array([k["keypoints"] for k in doc["keyframes"]], dtype=np.float64)
            times = np.array([k["t"] for k in doc["keyframes"]])
            where = f"{motion} on {name}"
            assert poses.shape[1:] == rest.shape and len(poses) >= 3, where
            assert np.isfinite(poses).all(), where
            assert (poses >= 0).all() and (poses <= SIZE).all(), where
            assert times[0] == 0 and times[-1] == 1 and np.all(np.diff(times) > 0), where
            np.testing.assert_array_equal(poses[0], rest)
            np.testing.assert_array_equal(poses[-1], rest)
            dl = np.abs(_edge_lengths(poses, rig.edges) - _edge_lengths(rest, rig.edges)).max()
            assert dl < 1e-6, (where, dl)
            assert np.abs(poses - rest).max() > 2.0, f"{where} does not move"


def test_wave_raises_a_limb_and_cycles_and_amplitude_scale() -> None:
    rig = load(example_path("pip.svg"), size=SIZE).rig
    one = build_keyframes("wave", rig, frames=48, size=SIZE)
    two = build_keyframes("wave", rig, frames=48, cycles=2, size=SIZE)
    assert len(two["keyframes"]) == len(one["keyframes"]) + 4  # two more waves (there and back)
    raised = np.array(one["keyframes"][1]["keypoints"])
    moved = np.linalg.norm(raised - rig.keypoints, axis=1)
    assert moved.max() > 30 and (moved > 1e-9).sum() <= 3  # one limb (Pip's arm: 3 keypoints) moved far
    hand = int(np.argmax(moved))
    assert raised[hand, 1] < rig.keypoints[hand, 1] - 30  # ... upwards
    small = build_keyframes("wave", rig, frames=48, amplitude=0.5, size=SIZE)
    assert np.abs(np.array(small["keyframes"][1]["keypoints"]) - rig.keypoints).max() < moved.max()


def test_key_times_fall_on_frames() -> None:
    rig = load(example_path("pip.svg"), size=SIZE).rig
    for frames in (8, 16, 24):
        doc = build_keyframes("walk", rig, frames=frames, size=SIZE)
        t = np.array([k["t"] for k in doc["keyframes"]]) * (frames - 1)
        np.testing.assert_allclose(t, np.round(t), atol=1e-9)


def test_unknown_motion_and_a_rig_without_limbs_are_input_errors() -> None:
    ring = Rig(np.array([[50.0, 50.0], [90.0, 50.0], [70.0, 90.0]]), np.array([[0, 1], [1, 2], [2, 0]]))
    assert limb_chains(ring.edges, 3) == []
    with pytest.raises(InputError, match="unknown motion"):
        build_keyframes("moonwalk", ring, frames=8)
    for motion in ("wave", "flap", "nod", "walk"):
        with pytest.raises(InputError, match="limb"):
            build_keyframes(motion, ring, frames=8, size=128)


def test_limb_chains_split_a_path_skeleton_and_stop_at_junctions() -> None:
    path = limb_chains(np.array([[0, 1], [1, 2], [2, 3], [3, 4]]), 5)
    assert sorted((lb.base, lb.chain) for lb in path) == [(2, (1, 0)), (2, (3, 4))]
    pip = load(example_path("pip.svg"), size=SIZE).rig
    limbs = {lb.tip: lb for lb in limb_chains(pip.edges, pip.num_keypoints)}
    assert limbs[6].base == 1 and limbs[6].chain == (2, 4, 6)
    assert limbs[11].base == 8 and limbs[11].chain == (9, 11)


def test_cli_motions_lists_one_line_each(capsys) -> None:
    assert main(["motions"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == len(available_motions())
    assert all(ln.split()[0] in available_motions() for ln in lines)


def test_cli_motion_errors_are_one_line_exit_2(tmp_path, capsys) -> None:
    pip = str(example_path("pip.svg"))
    rig = json.loads(example_path("pip_rig.json").read_text())
    m = len(rig["keypoints"])
    rig["edges"] = [[i, (i + 1) % m] for i in range(m)]  # one ring: no leaf, no limb
    ring = tmp_path / "ring_rig.json"
    ring.write_text(json.dumps(rig))
    cases = [(["animate", pip, "--out", str(tmp_path / "a"), "--motion", "moonwalk"], "unknown motion"),
             (["animate", pip, "--out", str(tmp_path / "b"), "--motion", "wave", "--rig", str(ring)], "limb"),
             (["animate", pip, "--out", str(tmp_path / "c"), "--motion", "wave", "--keyframes",
               str(example_path("pip_cheer_keyframes.json"))], "--motion")]
    for args, needle in cases:
        assert main(args) == 2, args
        err = capsys.readouterr().err
        lines = [ln for ln in err.splitlines() if ln.startswith("flexiclip: error:")]
        assert len(lines) == 1 and needle in lines[0] and "Traceback" not in err, err
    assert not (tmp_path / "a").exists() or not any((tmp_path / "a").iterdir())


def test_cli_motion_run_writes_its_key_poses_and_moves(tmp_path) -> None:
    out = tmp_path / "run"
    code = main(["animate", str(example_path("pip.svg")), "--motion", "wave", "--frames", "8", "--size", "48",
                 "--steps", "3", "--out", str(out), "--no-progress", "--threads", "1"])
    assert code == 0
    keys = json.loads((out / "keyframes.json").read_text())
    assert keys["format"] == "flexiclip-keyframes" and keys["loop"] is True and len(keys["keyframes"]) >= 5
    rest = np.array(keys["keyframes"][0]["keypoints"])
    assert np.abs(np.array(keys["keyframes"][1]["keypoints"]) - rest).max() > 5
    traj = np.array(json.loads((out / "trajectories.json").read_text())["keypoints"])
    assert traj.shape[0] == 8 and np.abs(traj[1:] - traj[0]).max() > 0.1  # three steps already move it
    # the written key poses run again as a --keyframes file
    code = main(["animate", str(example_path("pip.svg")), "--guidance", "keyframes", "--keyframes",
                 str(out / "keyframes.json"), "--frames", "8", "--size", "48", "--steps", "1",
                 "--out", str(tmp_path / "again"), "--no-progress", "--threads", "1"])
    assert code == 0
    assert json.loads((tmp_path / "again" / "keyframes.json").read_text())["keyframes"] == keys["keyframes"]


def test_demo_key_poses_need_several_segments_and_loop(tmp_path) -> None:
    from flexiclip.commands.demo import demo_config
    from flexiclip.train.components import resolve_key_poses, trajectory_shape

    cfg = demo_config(tmp_path / "demo")
    clip = load(example_path("pip.svg"), size=cfg.size)
    key = resolve_key_poses(cfg, clip)
    assert key is not None and len(key.times) == 7 and key.loop
    segments, looping = trajectory_shape(cfg, key)
    assert segments >= 6 and looping  # raise, two waves, lower: more than one Bézier can say
    arm = np.abs(key.poses - clip.rig.keypoints).max(axis=(0, 2))
    assert arm.max() > 40  # the waving hand travels far


def test_wave_moves_a_long_limb_not_an_ear() -> None:
    """An auto rig of a bat has two ears above two long wings: the wave moves a wing."""
    from tests._support.cliparts import SHARED_CLIPARTS

    rigs = _rigs(SHARED_CLIPARTS) + [("pip", load(example_path("pip.svg"), size=SIZE).rig)]
    for name, rig in rigs:
        limbs = limb_chains(rig.edges, rig.num_keypoints)
        chosen = wave_limb(rig.keypoints, limbs)
        longest = max(limb_length(rig.keypoints, lb) for lb in limbs)
        assert limb_length(rig.keypoints, chosen) >= 0.5 * longest, name
    # a bat-like rig: a body chain, two short ears on top, two long wings
    rest = np.array([[50, 50], [50, 42], [46, 34], [54, 34], [20, 48], [0, 44], [80, 48], [100, 44]], float)
    edges = np.array([[0, 1], [1, 2], [1, 3], [0, 4], [4, 5], [0, 6], [6, 7]])
    chosen = wave_limb(rest, limb_chains(edges, len(rest)))
    assert chosen.tip in (5, 7), chosen
