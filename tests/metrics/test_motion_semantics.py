"""Semantic checks of the built-in motions on synthetic keypoint trajectories."""

from __future__ import annotations

import json
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

from flexiclip.errors import InputError
from flexiclip.metrics.body_roles import (
    ANICLIPART_HUMAN_ROLES,
    BUNDLED_ROLES,
    MAN_DANCE_ROLES,
    BodyRoles,
)
from flexiclip.metrics.motion_semantics import check_motion, check_run, reversals
from tests._support.cliparts import EXAMPLES
from tests._support.cliparts import SHARED_CLIPARTS as SHARED

R = ANICLIPART_HUMAN_ROLES
N = 16
T = np.arange(N) / (N - 1)

#: A front-view human in AniClipart order (character's left on the image's right), 128-px canvas.
FRONT = np.array([
    [64, 30], [74, 45], [54, 45], [80, 60], [48, 60], [84, 75], [44, 75],
    [70, 75], [58, 75], [71, 95], [57, 95], [72, 115], [56, 115],
], dtype=float)
#: The same seen from its side: left and right overlap (2 px apart), arms hang, knees ahead.
SIDE = np.array([
    [64, 30], [65, 45], [63, 45], [66, 60], [62, 60], [66, 75], [62, 75],
    [65, 75], [63, 75], [66, 95], [62, 95], [65, 115], [63, 115],
], dtype=float)


def _rot(points: np.ndarray, pivot: np.ndarray, degrees: float) -> np.ndarray:
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return (points - pivot) @ np.array([[c, -s], [s, c]]).T + pivot


def _frames(rest: np.ndarray) -> np.ndarray:
    return np.repeat(rest[None], N, axis=0).copy()


def _turn(kp: np.ndarray, t: int, indices: list[int], pivot: int | np.ndarray, degrees: float) -> None:
    """Rotate keypoints ``indices`` of frame ``t`` about keypoint ``pivot`` (or a point)."""
    centre = kp[t, pivot] if isinstance(pivot, int) else pivot
    kp[t, indices] = _rot(kp[t, indices], centre.copy(), degrees)


def _neck(kp: np.ndarray, t: int) -> np.ndarray:
    return 0.5 * (kp[t, R.left_shoulder] + kp[t, R.right_shoulder])


# --- nod ---------------------------------------------------------------------------------------

def test_nod_turns_the_head() -> None:
    kp = _frames(FRONT)
    for t in range(N):
        _turn(kp, t, [R.head], _neck(kp, t), 12.0 * np.sin(2 * np.pi * T[t]))
    result = check_motion("nod", kp, R)
    assert result.passed, result
    assert result.measures["head_turn_deg"] == pytest.approx(24.0, abs=0.5)


def test_a_nod_that_moves_an_arm_fails() -> None:
    kp = _frames(FRONT)
    for t in range(N):
        _turn(kp, t, [R.head], _neck(kp, t), 2.0 * np.sin(2 * np.pi * T[t]))
        _turn(kp, t, [R.left_elbow, R.left_wrist], R.left_shoulder, 30.0 * np.sin(2 * np.pi * T[t]))
    result = check_motion("nod", kp, R)
    assert not result.passed
    assert set(result.failures) == {"head turns >= 8.0 deg", "limbs quieter than the head"}


def test_a_whole_body_turn_is_no_nod() -> None:
    kp = _frames(FRONT)
    for t in range(N):
        _turn(kp, t, list(range(13)), FRONT[11], 15.0 * np.sin(2 * np.pi * T[t]))
    assert check_motion("nod", kp, R).measures["head_turn_deg"] == pytest.approx(0.0, abs=1e-6)


# --- wave --------------------------------------------------------------------------------------

def _wave(wag: float = 35.0, raise_deg: float = -150.0) -> np.ndarray:
    """The left arm raised over frames 0–3, the forearm wagged ±``wag`` four times, lowered at the end."""
    kp = _frames(FRONT)
    up = np.clip(np.minimum(T / 0.2, (1 - T) / 0.15), 0, 1)
    wags = np.where((T > 0.2) & (T < 0.85), wag * np.sign(np.sin(2 * np.pi * (T - 0.2) / 0.3)), 0.0)
    for t in range(N):
        _turn(kp, t, [R.left_elbow, R.left_wrist], R.left_shoulder, raise_deg * up[t])
        _turn(kp, t, [R.left_wrist], R.left_elbow, wags[t])
    return kp


def test_wave_passes() -> None:
    result = check_motion("wave", _wave(), R)
    assert result.passed, result
    assert result.measures["arm"] == "left" and result.measures["reversals"] >= 3


def test_a_wave_below_the_shoulder_fails() -> None:
    result = check_motion("wave", _wave(raise_deg=-30.0), R)
    assert result.failures == ("hand reaches shoulder height",)


def test_a_wave_with_small_wags_fails() -> None:
    result = check_motion("wave", _wave(wag=8.0), R)
    assert result.failures == ("arm reverses >= 3 times by >= 25.0 deg",)


def test_a_wave_that_kicks_a_leg_fails() -> None:
    kp = _wave()
    for t in range(N):
        _turn(kp, t, [R.right_knee, R.right_ankle], R.right_hip, 20.0 * np.sin(np.pi * T[t]))
    assert check_motion("wave", kp, R).failures == ("legs move < 0.05 H",)


# --- walk --------------------------------------------------------------------------------------

def _side_walk(in_phase: bool = False) -> np.ndarray:
    kp = _frames(SIDE)
    for t in range(N):
        swing = 20.0 * np.sin(2 * np.pi * T[t])
        _turn(kp, t, [R.left_knee, R.left_ankle], R.left_hip, swing)
        _turn(kp, t, [R.right_knee, R.right_ankle], R.right_hip, swing if in_phase else -swing)
        kp[t, :R.left_hip] += (0.0, -3.0 * abs(np.sin(2 * np.pi * T[t])))  # the upper body bobs
        kp[t, [R.left_hip, R.right_hip]] += (0.0, -3.0 * abs(np.sin(2 * np.pi * T[t])))
    return kp


def test_side_walk_passes() -> None:
    result = check_motion("walk", _side_walk(), R)
    assert result.passed, result
    assert result.measures["view"] == "side" and result.measures["antiphase"]


def test_a_walk_with_legs_in_phase_fails() -> None:
    result = check_motion("walk", _side_walk(in_phase=True), R)
    assert result.failures == ("legs antiphase (side) or alternate lifts (front)",)


def test_front_walk_with_alternate_lifts_passes() -> None:
    kp = _frames(FRONT)
    for t in range(N):
        phase = np.sin(2 * np.pi * T[t])
        left, right = max(phase, 0.0), max(-phase, 0.0)
        kp[t, [R.left_knee, R.left_ankle]] += (0.0, -6.0 * left)  # feet lifted towards the hips
        kp[t, [R.right_knee, R.right_ankle]] += (0.0, -6.0 * right)
        kp[t, :R.left_knee] += (0.0, 2.0 * abs(phase))  # the body dips on each step
    result = check_motion("walk", kp, R)
    assert result.passed, result
    assert result.measures["view"] == "front" and result.measures["alternate_lifts"]


def test_front_scissor_steps_fail() -> None:
    kp = _frames(FRONT)
    for t in range(N):
        swing = 25.0 * np.sin(2 * np.pi * T[t])  # antiphase thighs that cross in front of each other
        _turn(kp, t, [R.left_knee, R.left_ankle], R.left_hip, swing)
        _turn(kp, t, [R.right_knee, R.right_ankle], R.right_hip, -swing)
        kp[t, :R.left_knee] += (0.0, 3.0 * abs(np.sin(2 * np.pi * T[t])))
    result = check_motion("walk", kp, R)
    assert result.measures["view"] == "front" and result.measures["antiphase"]
    assert result.failures == ("legs antiphase (side) or alternate lifts (front)",)


def test_alternate_lifts_that_go_sideways_fail() -> None:
    kp = _frames(FRONT)
    for t in range(N):
        phase = np.sin(2 * np.pi * T[t])
        left, right = max(phase, 0.0), max(-phase, 0.0)
        kp[t, [R.left_knee, R.left_ankle]] += (8.0 * left, -4.0 * left)  # splayed out more than up
        kp[t, [R.right_knee, R.right_ankle]] += (-8.0 * right, -4.0 * right)
        kp[t, :R.left_knee] += (0.0, 2.0 * abs(phase))
    result = check_motion("walk", kp, R)
    assert result.measures["lift_sideways"] == pytest.approx(8.0 / 6.0, abs=1e-3)  # the hips dip 2 px too
    assert not result.measures["alternate_lifts"] and not result.passed


def test_a_front_plie_fails() -> None:
    kp = _frames(FRONT)
    for t in range(N):
        a = 15.0 * np.sin(np.pi * T[t]) ** 2
        _turn(kp, t, [R.left_knee, R.left_ankle], R.left_hip, -a)  # legs open and close, mirrored
        _turn(kp, t, [R.right_knee, R.right_ankle], R.right_hip, a)
        kp[t, :R.left_knee] += (0.0, 3.0 * np.sin(np.pi * T[t]))
    assert not check_motion("walk", kp, R).passed


# --- jump --------------------------------------------------------------------------------------

def _jump(rise: float = 16.0, crouch: float = 4.0, feet_up: bool = True) -> np.ndarray:
    kp = _frames(FRONT)
    body = list(range(R.left_knee))
    for t, dy in enumerate([0, crouch, crouch, 0, -rise / 2, -rise, -rise / 2, 0, crouch, 0, 0, 0, 0, 0, 0, 0]):
        kp[t, body] += (0.0, dy)
        kp[t, R.left_knee:] += (0.0, min(dy, 0.0) if feet_up else 0.0)
    return kp


def test_jump_passes() -> None:
    result = check_motion("jump", _jump(), R)
    assert result.passed, result
    assert result.measures["peak_frame"] == 5


def test_a_jump_with_planted_feet_fails() -> None:
    assert check_motion("jump", _jump(feet_up=False), R).failures == ("both feet >= 0.02 H up at the peak",)


def test_a_low_hop_without_crouch_fails() -> None:
    result = check_motion("jump", _jump(rise=4.0, crouch=0.0), R)
    assert set(result.failures) == {"hips rise >= 0.08 H", "crouch or squash >= 0.02 H"}


# --- flap --------------------------------------------------------------------------------------

def _flap(right_sign: float) -> np.ndarray:
    kp = _frames(FRONT)
    for t in range(N):
        a = 40.0 * np.sin(2 * np.pi * T[t])
        _turn(kp, t, [R.left_elbow, R.left_wrist], R.left_shoulder, -a)
        _turn(kp, t, [R.right_elbow, R.right_wrist], R.right_shoulder, right_sign * a)
    return kp


def test_flap_passes() -> None:
    result = check_motion("flap", _flap(1.0), R)
    assert result.passed, result
    assert result.measures["mirror_corr"] == pytest.approx(1.0)


def test_a_flap_with_one_wing_the_wrong_way_fails() -> None:
    result = check_motion("flap", _flap(-1.0), R)
    assert result.failures == ("mirror correlation >= 0.8",)


# --- sway --------------------------------------------------------------------------------------

def test_sway_about_the_feet_passes() -> None:
    kp = _frames(FRONT)
    feet = 0.5 * (FRONT[R.left_ankle] + FRONT[R.right_ankle])
    for t in range(N):
        _turn(kp, t, list(range(13)), feet, 6.0 * np.sin(2 * np.pi * T[t]))
    result = check_motion("sway", kp, R)
    assert result.passed, result
    assert result.measures["rock_deg"] == pytest.approx(12.0, abs=0.1)


def test_a_sway_about_the_head_fails() -> None:
    kp = _frames(FRONT)
    for t in range(N):
        _turn(kp, t, list(range(13)), FRONT[R.head], 6.0 * np.sin(2 * np.pi * T[t]))
    assert check_motion("sway", kp, R).failures == ("feet move < 0.03 H",)


# --- helpers, roles, run folders ---------------------------------------------------------------

def test_reversals_need_legs_of_the_hysteresis() -> None:
    zigzag = np.array([0, 30, 0, 30, 0, 30], dtype=float)
    assert reversals(zigzag, 25.0) == [1, 2, 3, 4]
    assert reversals(zigzag, 31.0) == []
    assert reversals(np.array([0, 2, -1, 40, 38, 39, 10], dtype=float), 25.0) == [3]


def test_unknown_motion_and_bad_roles_are_value_errors() -> None:
    with pytest.raises(ValueError, match="no semantic check"):
        check_motion("spin", _frames(FRONT), R)
    with pytest.raises(ValueError, match="only 12"):
        check_motion("nod", _frames(FRONT)[:, :12], R)


def _edges_contain(edges: set[frozenset[int]], roles: BodyRoles) -> None:
    for side in ("left", "right"):
        for chain in (("shoulder", "elbow", "wrist"), ("hip", "knee", "ankle")):
            ids = [getattr(roles, f"{side}_{part}") for part in chain]
            ids = [i for i in ids if i is not None]
            for a, b in pairwise(ids):
                assert frozenset((a, b)) in edges, (side, chain)


@pytest.mark.parametrize("name", sorted(BUNDLED_ROLES))
def test_bundled_roles_follow_their_rigs(name: str) -> None:
    path = EXAMPLES / "pip_rig.json" if name == "pip" else EXAMPLES / "cliparts" / f"{name}_rig.json"
    rig = json.loads(path.read_text(encoding="utf-8"))
    kp, roles = np.array(rig["keypoints"]), BUNDLED_ROLES[name]
    _edges_contain({frozenset(e) for e in rig["edges"]}, roles)
    for side in ("left", "right"):
        assert kp[roles.head, 1] < kp[getattr(roles, f"{side}_shoulder"), 1] < kp[getattr(roles, f"{side}_hip"), 1]
        assert kp[getattr(roles, f"{side}_hip"), 1] < kp[getattr(roles, f"{side}_knee"), 1] \
            < kp[getattr(roles, f"{side}_ankle"), 1]
    # They face the viewer: the character's left is on the image's right.
    assert kp[roles.left_shoulder, 0] > kp[roles.right_shoulder, 0]
    assert kp[roles.left_ankle, 0] > kp[roles.right_ankle, 0]


@pytest.mark.parametrize(("name", "roles"), [("woman_wave", R), ("man_rap", R), ("man_jump", R),
                                               ("man_dance", MAN_DANCE_ROLES)])
def test_aniclipart_roles_follow_the_skeletons(name: str, roles: BodyRoles) -> None:
    skeleton = SHARED / name / f"{name}_skeleton.txt"
    if not skeleton.is_file():
        pytest.skip("../shared/cliparts is not here")
    edges = {frozenset(int(v) for v in line.split()) for line in skeleton.read_text().splitlines() if line.strip()}
    _edges_contain(edges, roles)


def test_check_run_reads_the_rest_from_rig_json(tmp_path: Path) -> None:
    kp = _flap(1.0)
    (tmp_path / "trajectories.json").write_text(json.dumps({"fps": 10, "size": [128, 128],
                                                             "keypoints": kp[1:].tolist()}))
    (tmp_path / "rig.json").write_text(json.dumps({"keypoints": FRONT.tolist()}))
    assert check_run(tmp_path, "flap", R).passed
    with pytest.raises(InputError):
        check_run(tmp_path / "nothing", "flap", R)
