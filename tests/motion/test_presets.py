"""Built-in motions on body parts: what each moves, that it reads as its name, `--motion` end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flexiclip.cli import main
from flexiclip.clipart.load import load
from flexiclip.examples import example_path
from flexiclip.errors import InputError
from flexiclip.guidance.keyframes import interpolate_poses, parse_keyframes
from flexiclip.metrics.body_roles import ANICLIPART_HUMAN_ROLES, BUNDLED_ROLES, MAN_DANCE_ROLES
from flexiclip.metrics.motion_semantics import check_motion
from flexiclip.motion.presets import available_motions, build_keyframes, fitting_motions
from flexiclip.motion.presets.posing import body_frame
from flexiclip.motion.presets.whole_body import leg_sets
from flexiclip.rig.body_labels import body_of
from flexiclip.rig.limb_chains import limb_chains, limb_length, wave_limb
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


def test_every_preset_on_every_rig_starts_at_rest_and_keeps_its_bones() -> None:
    from tests._support.cliparts import SHARED_CLIPARTS

    for name, rig in _rigs(SHARED_CLIPARTS):
        rest = rig.keypoints
        body = body_of(rig, size=SIZE)
        for motion in fitting_motions(body):
            doc = build_keyframes(motion, rig, frames=24, size=SIZE, body=body)
            poses = np.array([k["keypoints"] for k in doc["keyframes"]], dtype=np.float64)
            times = np.array([k["t"] for k in doc["keyframes"]])
            where = f"{motion} on {name}"
            assert poses.shape[1:] == rest.shape and len(poses) >= 3, where
            assert np.isfinite(poses).all(), where
            assert times[0] == 0 and times[-1] == 1 and np.all(np.diff(times) > 0), where
            np.testing.assert_array_equal(poses[0], rest)
            np.testing.assert_array_equal(poses[-1], rest)
            ratio = _edge_lengths(poses, rig.edges) / np.maximum(_edge_lengths(rest, rig.edges), 1e-9)
            if motion in ("wave", "flap"):  # rigid turns of a part about its joints
                assert np.abs(ratio - 1).max() < 1e-6, where
            else:  # legs foreshorten towards the viewer; a head turning in its triangle with the
                # shoulders draws nearer one and away from the other
                assert 0.6 < ratio.min() and ratio.max() < (1.15 if motion == "nod" else 1.0 + 1e-6), (
                    where, ratio.min(), ratio.max())
            assert np.abs(poses - rest).max() > 2.0, f"{where} does not move"


def test_wave_raises_one_hand_above_its_shoulder_and_cycles_and_amplitude_scale() -> None:
    rig = load(example_path("pip.svg"), size=SIZE).rig
    one = build_keyframes("wave", rig, frames=48, size=SIZE)
    two = build_keyframes("wave", rig, frames=48, cycles=2, size=SIZE)
    assert len(two["keyframes"]) == len(one["keyframes"]) + 2  # two more swings
    raised = np.array(one["keyframes"][1]["keypoints"])
    moved = np.linalg.norm(raised - rig.keypoints, axis=1)
    assert moved.max() > 30 and set(np.flatnonzero(moved > 1e-9)) in ({3, 5, 7}, {2, 4, 6})  # one arm only
    hand = int(np.argmax(moved))
    shoulder = 3 if hand == 7 else 2
    assert raised[hand, 1] < raised[shoulder, 1]  # the hand above its shoulder
    small = build_keyframes("wave", rig, frames=48, amplitude=0.5, size=SIZE)
    poses = np.array([k["keypoints"] for k in small["keyframes"]])
    full = np.array([k["keypoints"] for k in one["keyframes"]])
    assert np.ptp(poses[2:-1, hand], axis=0).max() < np.ptp(full[2:-1, hand], axis=0).max()  # smaller swings


def test_part_picks_what_moves_and_unknown_parts_are_one_line() -> None:
    rig = load(example_path("pip.svg"), size=SIZE).rig
    for part, arm in (("left arm", {3, 5, 7}), ("right_arm", {2, 4, 6})):
        doc = build_keyframes("wave", rig, frames=24, size=SIZE, part=part)
        moved = np.abs(np.array([k["keypoints"] for k in doc["keyframes"]]) - rig.keypoints).max(axis=(0, 2))
        assert set(np.flatnonzero(moved > 1e-9)) == arm, part
    with pytest.raises(InputError, match="no such part"):
        build_keyframes("wave", rig, frames=24, size=SIZE, part="tail")
    with pytest.raises(InputError, match="unknown part"):
        build_keyframes("wave", rig, frames=24, size=SIZE, part="elbow")


@pytest.mark.parametrize("name", ["pip", "girl", "robot"])
@pytest.mark.parametrize("motion", ["nod", "wave", "walk", "jump", "flap", "sway"])
def test_each_motion_reads_as_its_name_on_the_bundled_humans(name: str, motion: str) -> None:
    """The issue's semantic checks, on the in-betweens the run is fitted to."""
    path = example_path("pip.svg") if name == "pip" else example_path(f"cliparts/{name}.svg")
    clip = load(path, size=128)
    doc = build_keyframes(motion, clip.rig, frames=16, size=128, body=body_of(clip.rig, clip.alpha > 0.5, 128))
    times, poses, loop = parse_keyframes(doc, clip.rig.keypoints, 128, motion)
    frames = interpolate_poses(times, poses, 16, loop, clip.rig.edges)
    verdict = check_motion(motion, frames, BUNDLED_ROLES[name], clip.rig.keypoints)
    assert verdict.passed, (verdict.failures, verdict.measures)


@pytest.mark.parametrize("name", ["man_jump", "man_rap", "woman_wave", "man_dance"])
def test_each_motion_reads_as_its_name_on_the_aniclipart_humans(name: str) -> None:
    from tests._support.cliparts import SHARED_CLIPARTS

    svg = SHARED_CLIPARTS / name / f"{name}_scaled.svg"
    if not svg.is_file():
        pytest.skip("../shared/cliparts is not here")
    clip = load(svg, size=128)
    roles = MAN_DANCE_ROLES if name == "man_dance" else ANICLIPART_HUMAN_ROLES
    for motion in ("nod", "wave", "walk", "jump", "flap", "sway"):
        doc = build_keyframes(motion, clip.rig, frames=16, size=128)
        times, poses, loop = parse_keyframes(doc, clip.rig.keypoints, 128, motion)
        verdict = check_motion(motion, interpolate_poses(times, poses, 16, loop, clip.rig.edges), roles,
                               clip.rig.keypoints)
        assert verdict.passed, (motion, verdict.failures, verdict.measures)


def test_non_humans_get_their_own_versions() -> None:
    cases = {"dog": ("walk", "leg"), "bird": ("flap", "wing"), "octopus": ("wave", "tentacle")}
    for name, (motion, label) in cases.items():
        clip = load(example_path(f"cliparts/{name}.svg"), size=128)
        body = body_of(clip.rig, clip.alpha > 0.5, 128)
        doc = build_keyframes(motion, clip.rig, frames=16, size=128, body=body)
        poses = np.array([k["keypoints"] for k in doc["keyframes"]])
        moved = np.abs(poses - clip.rig.keypoints).max(axis=(0, 2)) > 1.0
        tips = [p.tip for p in body.find(label)]
        assert moved[tips].sum() >= (4 if label == "leg" else 1), (name, motion)
    dog = load(example_path("cliparts/dog.svg"), size=128)
    body = body_of(dog.rig, dog.alpha > 0.5, 128)
    first, second = leg_sets(dog.rig.keypoints, body.find("leg"), body_frame(body, dog.rig.keypoints), body)
    assert len(first) == len(second) == 2  # a four-legged walk moves diagonal pairs


def test_a_figure_at_the_border_is_not_refused() -> None:
    rig = load(example_path("pip.svg"), size=SIZE).rig
    shifted = Rig(rig.keypoints - [rig.keypoints[:, 0].min() - 1.0, 0.0], rig.edges)
    for motion in available_motions():
        assert len(build_keyframes(motion, shifted, frames=16, size=SIZE)["keyframes"]) >= 3, motion


def test_key_times_fall_on_frames() -> None:
    rig = load(example_path("pip.svg"), size=SIZE).rig
    for frames in (8, 16, 24):
        doc = build_keyframes("walk", rig, frames=frames, size=SIZE)
        t = np.array([k["t"] for k in doc["keyframes"]]) * frames  # a loop: one period of N frames
        np.testing.assert_allclose(t, np.round(t), atol=1e-9)
        assert t[-1] == frames  # the last key is the next period's frame 0


def test_unknown_motion_and_a_rig_without_the_part_are_input_errors_naming_what_fits() -> None:
    ring = Rig(np.array([[50.0, 50.0], [90.0, 50.0], [70.0, 90.0]]), np.array([[0, 1], [1, 2], [2, 0]]))
    with pytest.raises(InputError, match="unknown motion"):
        build_keyframes("moonwalk", ring, frames=8)
    for motion in ("wave", "flap", "nod", "walk"):
        with pytest.raises(InputError, match="motions that fit it: sway, jump"):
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
    from flexiclip.mocap.library import library

    lines = capsys.readouterr().out.strip().splitlines()  # the built-ins first, then the bundled clips
    assert len(lines) == len(library())
    assert [ln.split()[0] for ln in lines[: len(available_motions())]] == list(available_motions())


def test_cli_motion_errors_are_one_line_exit_2(tmp_path, capsys) -> None:
    pip = str(example_path("pip.svg"))
    rig = json.loads(example_path("pip_rig.json").read_text())
    m = len(rig["keypoints"])
    rig["edges"] = [[i, (i + 1) % m] for i in range(m)]  # one ring: no leaf, no limb
    for key in ("names", "parts", "labels_uncertain"):  # Pip's labels do not fit a ring
        rig.pop(key, None)
    ring = tmp_path / "ring_rig.json"
    ring.write_text(json.dumps(rig))
    cases = [(["animate", pip, "--out", str(tmp_path / "a"), "--motion", "moonwalk"], "unknown motion"),
             (["animate", pip, "--out", str(tmp_path / "b"), "--motion", "wave", "--rig", str(ring)], "fit it"),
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


def test_a_motion_that_would_leave_the_canvas_is_framed_whole(tmp_path) -> None:
    out = tmp_path / "jump"
    code = main(["animate", str(example_path("pip.svg")), "--motion", "jump", "--amplitude", "3", "--frames", "8",
                 "--size", "48", "--steps", "2", "--out", str(out), "--no-progress", "--threads", "1"])
    assert code == 0
    with np.load(out / "meshes.npz") as data:
        verts = data["vertices"]
    assert verts.min() >= 0.0 and verts.max() <= 48.0  # every vertex of every frame in the picture
    rig = load(example_path("pip.svg"), size=48).rig
    raw = build_keyframes("jump", rig, frames=8, amplitude=3, size=48)
    assert min(np.array(k["keypoints"])[:, 1].min() for k in raw["keyframes"]) < 0  # the jump leaves the top
    keys = json.loads((out / "keyframes.json").read_text())  # ... and is written as framed
    traj = np.array(json.loads((out / "trajectories.json").read_text())["keypoints"])
    for key in keys["keyframes"]:  # a loop of 8 frames: t = k / 8, and t = 1 is frame 0
        np.testing.assert_allclose(traj[round(key["t"] * 8) % 8], key["keypoints"], atol=1e-3)


def test_wave_with_nothing_to_wave_greets_with_the_head() -> None:
    """A penguin whose flippers are not in its rig: the head tilts, the legs stay, exit 0."""
    from flexiclip.rig.body import BodyPart
    from flexiclip.rig.body_labels import body_from_labels

    kp = np.array([[50.0, 20.0], [50.0, 40.0], [50.0, 60.0], [42.0, 80.0], [58.0, 80.0]])
    rig = Rig(kp, np.array([[0, 1], [1, 2], [2, 3], [2, 4]]))
    parts = [BodyPart("head", None, (0,), (1,)), BodyPart("torso", None, (2, 1), (2,)),
             BodyPart("leg", "left", (4,), (2,)), BodyPart("leg", "right", (3,), (2,))]
    body = body_from_labels(kp, parts)
    assert "wave" in fitting_motions(body)
    poses = np.array([k["keypoints"] for k in build_keyframes("wave", rig, frames=16, size=100,
                                                                    body=body)["keyframes"]])
    moved = np.abs(poses - kp).max(axis=(0, 2))
    assert moved[0] > 3.0 and moved[1:].max() < 1e-9


def test_a_side_view_walk_swings_its_leg_sets_in_antiphase() -> None:
    """The dog (side view, four legs): while one diagonal pair swings forward the other swings back,
    so the two sets' leg angles are anticorrelated (in phase, the walk would read as a hop)."""
    dog = load(example_path("cliparts/dog.svg"), size=128)
    body = body_of(dog.rig, dog.alpha > 0.5, 128)
    assert body.view == "side"
    rest = dog.rig.keypoints
    legs = body.find("leg")
    first, second = leg_sets(rest, legs, body_frame(body, rest), body)
    doc = build_keyframes("walk", dog.rig, frames=16, size=128, body=body)
    times, poses, loop = parse_keyframes(doc, rest, 128, "walk")
    frames = interpolate_poses(times, poses, 16, loop, dog.rig.edges)

    def swing(i: int) -> np.ndarray:  # (N,) angle of the thigh (hip to knee), radians from rest
        base, knee = list(legs[i].base), legs[i].chain[0]
        d = frames[:, knee] - frames[:, base].mean(axis=1)
        r = rest[knee] - rest[base].mean(axis=0)
        return np.arctan2(d[:, 1], d[:, 0]) - np.arctan2(r[1], r[0])

    for a in first:
        for b in second:
            sa, sb = swing(a), swing(b)
            assert np.ptp(sa) > np.radians(10) and np.ptp(sb) > np.radians(10)
            assert np.corrcoef(sa, sb)[0, 1] < -0.3, (a, b, np.corrcoef(sa, sb)[0, 1])  # -0.46 to -0.81; in phase +0.9
    for same in (first, second):  # and the legs of one set together
        assert np.corrcoef(swing(same[0]), swing(same[1]))[0, 1] > 0.5  # 0.72-0.73
