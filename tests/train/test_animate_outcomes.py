"""What users rely on from a whole `flexiclip animate` run, read back from its run folder.

* the key poses (``--keyframes`` or ``--motion``) are reached at their key frames;
* a large built-in motion leaves no folded triangle, and the fast local unfold did it;
* a resumed run stops on the plateau at the step the uninterrupted run stops at.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest

from flexiclip.cli import main
from flexiclip.guidance.keyframes import key_frames
from flexiclip.train.animate import animate

from tests._support.cliparts import EXAMPLES
from tests._support.meshes import signed_areas
from tests._support.runs import KEYFRAMES, animate_argv, animate_killed_at_step, tiny_config

GIRL = str(EXAMPLES / "cliparts" / "girl.svg")
#: How close the run's keypoints come to the key poses at the key frames (trajectories.json keeps 1e-4 px).
KEY_POSE_TOLERANCE = 1e-3


def key_pose_misses(run: Path, frames: int) -> np.ndarray:
    """``(K, M)`` px between the run's keypoints at each key frame and the key pose it promised.

    The key poses are the run folder's ``keyframes.json`` (as framed, for a built-in motion that
    was scaled to the canvas); key ``t`` is shown at frame ``round(t (N - 1))``, or
    ``round(t N) mod N`` in a loop (the clip's time grid).
    """
    keypoints = np.asarray(json.loads((run / "trajectories.json").read_text())["keypoints"])
    assert keypoints.shape[0] == frames
    doc = json.loads((run / "keyframes.json").read_text())
    times = np.array([k["t"] for k in doc["keyframes"]])
    poses = np.array([k["keypoints"] for k in doc["keyframes"]])
    return np.linalg.norm(keypoints[key_frames(times, frames, bool(doc.get("loop")))] - poses, axis=-1)


def flipped_faces(run: Path) -> np.ndarray:
    """``(N,)`` faces of each frame of ``meshes.npz`` turned over from their rest orientation."""
    data = np.load(run / "meshes.npz")
    rest_sign = np.sign(signed_areas(data["rest"], data["faces"]))
    return (np.sign(signed_areas(data["vertices"], data["faces"])) != rest_sign).sum(axis=-1)


@pytest.mark.parametrize("guide", [("--guidance", "keyframes", "--keyframes", KEYFRAMES), ("--motion", "wave")],
                         ids=["keyframes", "motion"])
def test_a_run_reaches_its_key_poses_at_the_key_frames(tmp_path, guide) -> None:
    out = tmp_path / "run"
    assert main(animate_argv(out, *guide, frames=9, size=48, steps=3)) == 0
    misses = key_pose_misses(out, 9)
    assert misses.shape[0] >= 3  # rest, at least one key pose, rest
    # unpinned, the fitted curves miss by 0.1 px (keyframes) to 0.6 px (wave) here
    assert misses.max() < KEY_POSE_TOLERANCE, misses.max()


def test_a_large_motion_leaves_no_folded_face_and_the_local_unfold_did_it(tmp_path, caplog) -> None:
    """girl waving at 1.5x folds 3 faces at the shoulder in one frame unless the fold is refined."""
    caplog.set_level(logging.DEBUG, logger="flexiclip.deform.flip_free_refine")
    out = tmp_path / "run"
    argv = animate_argv(out, "--motion", "wave", "--amplitude", "1.5", "--no-motion-fit", frames=12, size=64, steps=2)
    argv[1] = GIRL
    assert main(argv) == 0
    assert flipped_faces(out).tolist() == [0] * 12
    said = [r.getMessage() for r in caplog.records if r.name == "flexiclip.deform.flip_free_refine"]
    # a small fold: the local Levenberg-Marquardt solve unfolds it, not the whole-mesh L-BFGS fallback
    assert len(said) == 1 and "unfolded by the local solve" in said[0], said
    assert key_pose_misses(out, 12).max() < KEY_POSE_TOLERANCE  # the refinement keeps the keypoints


def plateau_config(tmp_path: Path, name: str):
    cfg = tiny_config(tmp_path / name, size=48, frames=6, face_area=0.0025, guidance="keyframes",
                      keyframes=KEYFRAMES)
    cfg.optim.steps, cfg.optim.warmup_steps, cfg.optim.checkpoint_every = 40, 1, 2
    cfg.optim.plateau_patience, cfg.optim.plateau_tolerance = 3, 0.5  # "50 % better" never comes after step 1
    return cfg


def stopped_at(run: Path) -> tuple[int, str | None]:
    last = json.loads((run / "log.jsonl").read_text().splitlines()[-1])
    return int(last["step"]), last.get("stopped")


def test_a_resumed_run_stops_on_the_plateau_at_the_uninterrupted_step(tmp_path, monkeypatch) -> None:
    whole = animate(plateau_config(tmp_path, "whole"), progress=False)
    assert stopped_at(tmp_path / "whole") == (whole.steps_done, "plateau") and whole.steps_done < 40

    part = plateau_config(tmp_path, "part")
    animate_killed_at_step(part, monkeypatch, 3)  # after the checkpoint at step 2, which holds the plateau's best
    assert 2 < whole.steps_done  # the checkpoint came before the stop, so the resumed run decides it
    resumed = animate(part, resume=True, progress=False)
    assert resumed.steps_done == whole.steps_done
    assert stopped_at(tmp_path / "part") == (whole.steps_done, "plateau")
