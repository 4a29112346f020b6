"""presets: each name goes to its beats (wave to greet or swish where the body says so), the key times
are the rounded cumulative durations, keys that share a frame are dropped as documented, and bad input is
refused with its one-line message."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from flexiclip.errors import InputError
from flexiclip.guidance.keyframes import parse_keyframes
from flexiclip.motion.presets import MOTIONS, available_motions, build_keyframes, motion_beats
from flexiclip.motion.presets.limbs import flap_beats, greet_beats, nod_beats, swish_beats, wave_beats
from flexiclip.motion.presets.posing import body_frame
from flexiclip.motion.presets.whole_body import jump_beats, sway_beats, walk_beats
from flexiclip.rig.body import Body, BodyPart
from flexiclip.rig.rig import Rig

from tests.motion.presets.test_whole_body import ARMS, LEGS, _figure

HEAD = BodyPart("head", None, (0,), (1,))
TORSO = BodyPart("torso", None, (2, 1), (2,))


def _body(parts: list[BodyPart], num_keypoints: int) -> Body:
    return Body(parts=tuple(parts), names=(None,) * num_keypoints, view="front", orientation="upright",
                up=(0.0, -1.0))


def _human() -> tuple[Rig, Body]:
    kp, edges = _figure()
    return Rig(kp, edges), _body([HEAD, TORSO, *ARMS, *LEGS], len(kp))


def _tailed(chain: tuple[int, ...], label: str = "tail") -> tuple[Rig, Body, BodyPart]:
    kp, edges = _figure()
    kp = np.vstack([kp, [[60.0, 55.0], [70.0, 60.0]]])
    edges = np.vstack([edges, [[2, 11], [11, 12]]])
    tail = BodyPart(label, None, chain, (2,))
    return Rig(kp, edges), _body([HEAD, TORSO, *LEGS, tail], len(kp)), tail


def _same(got: list[tuple[np.ndarray, float]], want: list[tuple[np.ndarray, float]]) -> None:
    assert [d for _, d in got] == [d for _, d in want]
    for (p, _), (q, _) in zip(got, want):
        np.testing.assert_array_equal(p, q)


def test_available_motions_are_the_six_in_order_and_a_copy() -> None:
    motions = available_motions()
    assert list(motions) == list(MOTIONS) == ["sway", "jump", "wave", "flap", "nod", "walk"]
    assert all(isinstance(v, str) and v for v in motions.values())
    motions.clear()
    assert len(available_motions()) == 6


@pytest.mark.parametrize(("cycles", "amplitude"), [(1.0, 1.0), (2.0, 0.5)])
def test_each_name_goes_to_its_beats_with_the_rest_frame_cycles_and_amplitude(cycles: float,
                                                                             amplitude: float) -> None:
    rig, body = _human()
    rest, edges = rig.keypoints, rig.edges
    frame = body_frame(body, rest)
    want = {
        "wave": wave_beats(rest, body, edges, frame, ARMS[0], cycles, amplitude),  # both level: the right arm
        "flap": flap_beats(rest, body, edges, frame, (ARMS[1], ARMS[0]), cycles, amplitude),
        "nod": nod_beats(rest, body, edges, frame, HEAD, cycles, amplitude),
        "walk": walk_beats(rest, body, edges, frame, LEGS, ARMS, cycles, amplitude),
        "jump": jump_beats(rest, body, edges, frame, LEGS, ARMS, cycles, amplitude),
        "sway": sway_beats(rest, body, edges, frame, LEGS, ARMS, cycles, amplitude),
    }
    for name in MOTIONS:
        _same(motion_beats(name, rig, body, cycles=cycles, amplitude=amplitude), want[name])
    _same(motion_beats("wave", rig, body, cycles=cycles, amplitude=amplitude, part="left arm"),
          wave_beats(rest, body, edges, frame, ARMS[1], cycles, amplitude))


def test_the_defaults_are_one_cycle_at_full_amplitude() -> None:
    rig, body = _human()
    for name in MOTIONS:
        _same(motion_beats(name, rig, body), motion_beats(name, rig, body, cycles=1.0, amplitude=1.0))


def test_integer_keypoints_and_flat_edges_are_read_as_float64_pairs() -> None:
    rig, body = _human()
    ints = Rig(np.round(rig.keypoints).astype(np.int64), rig.edges.reshape(-1))
    floats = Rig(np.round(rig.keypoints), rig.edges)
    for name in MOTIONS:
        got = motion_beats(name, ints, body, cycles=1.0, amplitude=0.7)
        assert all(p.dtype == np.float64 for p, _ in got)
        _same(got, motion_beats(name, floats, body, cycles=1.0, amplitude=0.7))


def test_wave_swishes_a_tail_tentacle_or_fin_of_two_keypoints_and_waves_a_shorter_one() -> None:
    for label in ("tail", "tentacle", "fin"):
        rig, body, tail = _tailed((11, 12), label)
        frame = body_frame(body, rig.keypoints)
        _same(motion_beats("wave", rig, body, cycles=1.0, amplitude=1.0),
              swish_beats(rig.keypoints, body, rig.edges, frame, tail, 1.0, 1.0))
    rig, body, stub = _tailed((11,))
    frame = body_frame(body, rig.keypoints)
    _same(motion_beats("wave", rig, body), wave_beats(rig.keypoints, body, rig.edges, frame, stub, 1.0, 1.0))
    rig, body, claw = _tailed((11, 12), "claw")
    _same(motion_beats("wave", rig, body), wave_beats(rig.keypoints, body, rig.edges, frame, claw, 1.0, 1.0))


def test_wave_with_only_a_head_greets_and_says_so(caplog: pytest.LogCaptureFixture) -> None:
    rig, human = _human()
    body = _body([HEAD, TORSO, *LEGS], rig.num_keypoints)
    frame = body_frame(body, rig.keypoints)
    with caplog.at_level(logging.WARNING, logger="flexiclip.motion.presets"):
        got = motion_beats("wave", rig, body, cycles=2.0, amplitude=0.5)
    _same(got, greet_beats(rig.keypoints, body, rig.edges, frame, HEAD, 2.0, 0.5))
    assert [r.getMessage() for r in caplog.records] == [
        "no arm, wing, tentacle, tail or fin to wave: the head greets instead (or pick one with --part)"]
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="flexiclip.motion.presets"):
        asked = motion_beats("wave", rig, body, part="head")  # asked for: the head waves, no warning
    _same(asked, wave_beats(rig.keypoints, body, rig.edges, frame, HEAD, 1.0, 1.0))
    assert not caplog.records
    with caplog.at_level(logging.WARNING, logger="flexiclip.motion.presets"):
        motion_beats("wave", rig, human)
    assert not caplog.records  # arms to wave: no greeting


def test_walk_needs_two_legs_and_unknown_names_are_refused_by_motion_beats() -> None:
    rig, _ = _human()
    one_leg = _body([HEAD, TORSO, *ARMS, LEGS[0]], rig.num_keypoints)
    with pytest.raises(InputError) as err:
        motion_beats("walk", rig, one_leg)
    assert str(err.value) == "--motion walk: this rig has no two legs; motions that fit it: sway, jump, wave, flap, nod"
    with pytest.raises(InputError) as err:
        motion_beats("Wave", rig, one_leg)
    assert str(err.value) == ("unknown motion 'Wave'; choose from sway, jump, wave, flap, nod, walk "
                              "(see `flexiclip motions`)")


def _documented_keys(durations: list[float], frames: int) -> tuple[list[int], list[float]]:
    """Which keys are kept and their times, by the docstring: each key on its rounded frame of the
    ``N``-frame period; a key on the frame of the key kept before it is dropped, except the last,
    which takes the frame from the key before it."""
    cum = np.cumsum(durations, dtype=np.float64)
    at = [int(round(c / cum[-1] * frames)) for c in cum]
    kept = [0]
    for i in range(1, len(at)):
        if at[i] > at[kept[-1]]:
            kept.append(i)
        elif i == len(at) - 1:
            kept[-1] = i  # the last key (frame N > 0) never shares the first key's frame 0
    return kept, [at[i] / frames for i in kept]


@pytest.mark.parametrize("frames", [2, 3, 4, 5, 7, 12, 24])
@pytest.mark.parametrize("name", ["wave", "walk", "jump", "nod"])
def test_key_poses_sit_on_rounded_frames_and_the_last_key_wins_its_frame(frames: int, name: str) -> None:
    rig, body = _human()
    beats = motion_beats(name, rig, body, cycles=2.0)
    kept, times = _documented_keys([d for _, d in beats], frames)
    doc = build_keyframes(name, rig, frames=frames, cycles=2.0, body=body)
    assert [k["t"] for k in doc["keyframes"]] == times
    assert all(type(k["t"]) is float for k in doc["keyframes"])
    assert len(doc["keyframes"]) == len(kept) >= 2
    parse_keyframes(doc, rig.keypoints, 128)  # increasing times: ``--keyframes`` reads it back
    for i, key in zip(kept, doc["keyframes"]):
        np.testing.assert_array_equal(key["keypoints"], rig.keypoints if i in (0, len(beats) - 1) else beats[i][0])
    assert doc["keyframes"][0]["keypoints"] == doc["keyframes"][-1]["keypoints"] == rig.keypoints.tolist()


def test_keyframes_object_fields() -> None:
    rig, body = _human()
    doc = build_keyframes("nod", rig, frames=8, body=body)
    assert {k: v for k, v in doc.items() if k != "keyframes"} == {
        "format": "flexiclip-keyframes", "version": 1, "loop": True, "motion": "nod"}
    doc = build_keyframes("wave", rig, frames=8, body=body, part="left arm", size=np.int64(96))
    assert doc["part"] == "left arm" and doc["size"] == 96 and type(doc["size"]) is int


def test_body_is_read_from_the_rig_when_not_given() -> None:
    rig, body = _human()
    labelled = Rig(rig.keypoints, rig.edges, parts=list(body.parts))
    assert build_keyframes("wave", labelled, frames=8) == build_keyframes("wave", rig, frames=8, body=body)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"frames": 1}, "a motion needs at least 2 frames, got 1"),
    ({"frames": 0}, "a motion needs at least 2 frames, got 0"),
    ({"frames": 8, "cycles": 0.0}, "--cycles and --amplitude must be positive numbers"),
    ({"frames": 8, "cycles": -1.0}, "--cycles and --amplitude must be positive numbers"),
    ({"frames": 8, "amplitude": 0.0}, "--cycles and --amplitude must be positive numbers"),
    ({"frames": 8, "cycles": float("inf")}, "--cycles and --amplitude must be positive numbers"),
    ({"frames": 8, "amplitude": float("inf")}, "--cycles and --amplitude must be positive numbers"),
    ({"frames": 8, "cycles": float("nan")}, "--cycles and --amplitude must be positive numbers"),
    ({"frames": 8, "amplitude": float("nan")}, "--cycles and --amplitude must be positive numbers"),
])
def test_bad_numbers_are_one_line_input_errors(kwargs: dict, message: str) -> None:
    rig, body = _human()
    with pytest.raises(InputError) as err:
        build_keyframes("nod", rig, body=body, **kwargs)
    assert str(err.value) == message
    assert build_keyframes("nod", rig, body=body, frames=2, cycles=1e-3, amplitude=1e-3)["motion"] == "nod"


def test_unknown_motions_empty_rigs_and_non_finite_poses_are_refused() -> None:
    rig, body = _human()
    with pytest.raises(InputError) as err:
        build_keyframes("moonwalk", rig, frames=8, body=body)
    assert str(err.value) == ("unknown motion 'moonwalk'; choose from sway, jump, wave, flap, nod, walk "
                              "(see `flexiclip motions`)")
    with pytest.raises(InputError) as err:
        build_keyframes("sway", Rig(np.zeros((0, 2)), np.zeros((0, 2), dtype=np.int64)), frames=8, body=body)
    assert str(err.value) == "--motion sway: the rig has no keypoints"
    kp = rig.keypoints.copy()
    kp[0] = np.nan  # the head's tip
    with pytest.raises(InputError) as err:
        build_keyframes("nod", Rig(kp, rig.edges), frames=8, body=body)
    assert str(err.value) == "--motion nod: the key poses are not finite for this rig"


def test_flap_and_nod_take_the_asked_part_and_name_the_motion_when_it_is_missing() -> None:
    kp, edges = _figure()
    kp = np.vstack([kp, [[20.0, 20.0], [80.0, 20.0]]])
    edges = np.vstack([edges, [[1, 11], [1, 12]]])
    wings = [BodyPart("wing", "left", (12,), (1,)), BodyPart("wing", "right", (11,), (1,))]
    rig, body = Rig(kp, edges), _body([HEAD, TORSO, *ARMS, *LEGS, *wings], len(kp))
    frame = body_frame(body, kp)
    _same(motion_beats("flap", rig, body), flap_beats(kp, body, edges, frame, (wings[0], wings[1]), 1.0, 1.0))
    _same(motion_beats("flap", rig, body, part="arms"),
          flap_beats(kp, body, edges, frame, (ARMS[1], ARMS[0]), 1.0, 1.0))
    for name, part in (("flap", "tail"), ("nod", "tail"), ("wave", "tail")):
        with pytest.raises(InputError) as err:
            motion_beats(name, rig, body, part=part)
        assert str(err.value).startswith(f"--motion {name} --part 'tail': this rig has no such part (its parts: ")
    headless = _body([TORSO, *LEGS], len(kp))
    with pytest.raises(InputError) as err:
        motion_beats("nod", rig, headless)
    assert str(err.value) == ("--motion nod: this rig has no head (its parts: torso, right leg, left leg); "
                              "motions that fit it: sway, jump, walk")
    with pytest.raises(InputError) as err:
        motion_beats("flap", rig, headless)
    assert str(err.value).startswith("--motion flap: this rig has no mirror pair of wings or arms")


def test_a_rig_of_one_keypoint_still_sways_and_jumps() -> None:
    rig = Rig(np.array([[30.0, 40.0]]), np.zeros((0, 2), dtype=np.int64))
    body = _body([], 1)
    for name in ("sway", "jump"):
        keys = build_keyframes(name, rig, frames=8, body=body)["keyframes"]
        assert len(keys) >= 3 and keys[0]["keypoints"] == keys[-1]["keypoints"] == [[30.0, 40.0]]
