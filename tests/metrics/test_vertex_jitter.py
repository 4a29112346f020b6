"""VJ (vertex jitter) and DS/AE/MV read from the final mesh's keypoint vertices."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flexiclip.metrics import compute_run_metrics
from flexiclip.metrics.vertex_jitter import vertex_jitter

from tests._support.meshes import square_mesh


def test_constant_velocity_has_no_jitter_and_alternation_has_4a() -> None:
    t = np.arange(6.0)[:, None, None]
    rest = np.random.default_rng(0).normal(size=(5, 2)) * 10
    assert vertex_jitter(rest + t * np.array([1.5, -2.0])) == pytest.approx(0.0, abs=1e-12)
    a = 0.75
    sign = (-1.0) ** np.arange(6)[:, None, None]
    assert vertex_jitter(rest + sign * np.array([a, 0.0])) == pytest.approx(4 * a)
    with pytest.raises(ValueError):
        vertex_jitter(rest[None].repeat(2, 0))


def test_run_metrics_read_the_final_mesh_keypoints_and_report_vj(tmp_path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    rest, faces = square_mesh(8.0)
    n = 5
    t = np.arange(n, dtype=np.float64)[:, None, None]
    vertices = rest + t * np.array([3.0, 4.0])  # rigid translation at 5 px/frame
    vertices[2, 1] += np.array([0.0, 2.0])  # one vertex (not a keypoint's) jumps at frame 2
    # trajectories.json says the keypoints do not move at all: DS must come from the meshes
    (run / "trajectories.json").write_text(json.dumps({"fps": 8, "size": [16, 16],
                                                       "keypoints": np.repeat(rest[None, [0, 2]], n, 0).tolist()}))
    np.savez(run / "meshes.npz", vertices=vertices, faces=faces, rest=rest)
    np.savez(run / "mesh.npz", vertices=rest, faces=faces, keypoint_ids=np.array([0, 2]))
    m = compute_run_metrics(run)
    assert m["inputs"]["keypoints"] == "meshes.npz"
    assert m["DS"] == pytest.approx(5.0)
    assert m["AE"] == pytest.approx(25.0 * np.mean(np.arange(n) ** 2))
    # VJ: the jump of vertex 1 at frame 2 gives second differences 2, 4, 2 over frames 1..3
    assert m["VJ"] == pytest.approx((2 + 4 + 2) / (3 * 4))
    assert m["units"]["VJ"] == "px/frame^2" and m["better"]["VJ"] == "lower"
