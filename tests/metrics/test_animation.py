"""Animation metrics against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from flexiclip.metrics import (
    animation_energy,
    deformation_smoothness,
    geometric_deviation,
    motion_vibrancy,
    temporal_consistency,
)

# A unit square split into two triangles, plus one far triangle.
REST = np.array(
    [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [5.0, 5.0], [7.0, 5.0], [5.0, 6.0]]
)
FACES = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]])


def constant_velocity(n: int, v: tuple[float, float]) -> np.ndarray:
    """Two keypoints starting at different places, both moving v px/frame."""
    t = np.arange(n, dtype=np.float64)[:, None, None]
    start = np.array([[[10.0, 20.0], [-3.0, 7.0]]])
    return start + t * np.asarray(v)


def test_constant_velocity_ds_and_ae() -> None:
    n, v = 5, (3.0, 4.0)  # |v| = 5
    kp = constant_velocity(n, v)
    # d_t - d_{t-1} = v for every t, so DS = |v| = 5.
    assert deformation_smoothness(kp) == pytest.approx(5.0, abs=1e-12)
    # ‖p_t - p_0‖² = 25 t², mean over t = 0..4 of t² = (0+1+4+9+16)/5 = 6.
    assert animation_energy(kp) == pytest.approx(25.0 * 6.0, abs=1e-9)


def test_ds_counts_only_steps_not_offsets() -> None:
    # One keypoint: x = 0, 2, 2, 5  -> steps 2, 0, 3 -> DS = 5/3.
    kp = np.array([[[0.0, 0.0]], [[2.0, 0.0]], [[2.0, 0.0]], [[5.0, 0.0]]])
    assert deformation_smoothness(kp) == pytest.approx(5.0 / 3.0)
    # AE = (0 + 4 + 4 + 25) / 4.
    assert animation_energy(kp) == pytest.approx(33.0 / 4.0)


def test_mv_of_oscillation_and_mixed_keypoints() -> None:
    a = 2.5
    x = np.array([a, -a, a, -a, a, -a])
    osc = np.stack([x + 40.0, np.full_like(x, 9.0)], axis=-1)[:, None, :]  # (6, 1, 2)
    assert motion_vibrancy(osc) == pytest.approx(a)
    # Second keypoint on a 3-4-5 diagonal: ±(3, 4) -> RMS distance 5; mean (a + 5)/2.
    diag = np.stack([3.0 * np.sign(x), 4.0 * np.sign(x)], axis=-1)[:, None, :]
    both = np.concatenate([osc, diag], axis=1)
    assert motion_vibrancy(both) == pytest.approx((a + 5.0) / 2.0)
    # Three positions 0, 1, 2 on x: population variance 2/3 -> sqrt(2/3).
    three = np.array([[[0.0, 1.0]], [[1.0, 1.0]], [[2.0, 1.0]]])
    assert motion_vibrancy(three) == pytest.approx(math.sqrt(2.0 / 3.0))


def test_static_clip_is_zero() -> None:
    kp = np.repeat(np.array([[[3.0, 4.0], [7.0, 1.0]]]), 6, axis=0)
    assert motion_vibrancy(kp) == 0.0
    assert deformation_smoothness(kp) == 0.0
    assert animation_energy(kp) == 0.0
    frames = np.repeat(np.random.default_rng(0).integers(0, 256, (1, 8, 9, 3), np.uint8), 4, 0)
    assert temporal_consistency(frames) == 0.0
    verts = np.repeat(REST[None], 3, axis=0)
    assert geometric_deviation(verts, REST, FACES) == 0.0


def test_tc_known_constant_difference() -> None:
    base = np.full((1, 4, 5, 3), 100, np.uint8)
    frames = np.concatenate([base, base + 7, base + 7, base + 1])  # diffs 7, 0, 6
    assert temporal_consistency(frames) == pytest.approx((7 + 0 + 6) / 3)
    # uint8 must not wrap around: 100 -> 93 is a difference of 7, not 249.
    assert temporal_consistency(np.concatenate([base, base - 7])) == pytest.approx(7.0)
    # float frames in [0, 1] are reported on the same 0-255 scale.
    f = np.concatenate([np.full((1, 2, 2, 3), 0.2), np.full((1, 2, 2, 3), 0.6)])
    assert temporal_consistency(f) == pytest.approx(0.4 * 255.0)
    assert temporal_consistency(torch.from_numpy(f).float()) == pytest.approx(102.0, abs=1e-4)


def test_gd_uniform_scaling_is_100_percent_and_rigid_is_zero() -> None:
    frames = np.stack([2.0 * REST, 2.0 * REST + np.array([10.0, -3.0])])
    assert geometric_deviation(frames, REST, FACES) == pytest.approx(100.0, abs=1e-10)
    # Scaling by 1.5 gives 50 %; a rotation plus translation gives 0 %.
    c, s = math.cos(0.7), math.sin(0.7)
    rot = REST @ np.array([[c, -s], [s, c]]).T + np.array([4.0, 2.0])
    assert geometric_deviation(np.stack([1.5 * REST]), REST, FACES) == pytest.approx(50.0)
    assert geometric_deviation(rot[None], REST, FACES) == pytest.approx(0.0, abs=1e-10)


def test_gd_hand_computed_stretch_averages_over_frames() -> None:
    rest = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    faces = np.array([[0, 1, 2]])
    stretched = rest * np.array([1.5, 1.0])
    # Edges: x-leg 1 -> 1.5 (0.5), hypotenuse sqrt(2) -> sqrt(3.25), y-leg unchanged (0).
    per_tri = (0.5 + abs(math.sqrt(3.25) / math.sqrt(2.0) - 1.0) + 0.0) / 3.0
    assert geometric_deviation(stretched[None], rest, faces) == pytest.approx(100 * per_tri)
    # Mean over ALL frames: one rest frame + one stretched frame halves it.
    both = np.stack([rest, stretched])
    assert geometric_deviation(both, rest, faces) == pytest.approx(50 * per_tri)


def test_torch_input_matches_numpy() -> None:
    kp = constant_velocity(4, (1.0, -2.0))
    t = torch.from_numpy(kp)
    assert deformation_smoothness(t) == pytest.approx(deformation_smoothness(kp))
    assert motion_vibrancy(t.float()) == pytest.approx(motion_vibrancy(kp), rel=1e-6)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: deformation_smoothness(np.zeros((5, 2))), r"\(N, M, 2\)"),
        (lambda: deformation_smoothness(np.zeros((1, 3, 2))), "at least 2 frames"),
        (lambda: animation_energy(np.zeros((4, 3, 3))), r"\(N, M, 2\)"),
        (lambda: motion_vibrancy(np.full((2, 1, 2), np.nan)), "NaN"),
        (lambda: temporal_consistency(np.zeros((3, 4, 4), np.uint8)), r"\(N, H, W, 3\)"),
        (lambda: temporal_consistency(np.zeros((1, 4, 4, 3), np.uint8)), "at least 2"),
        (lambda: temporal_consistency(np.full((2, 4, 4, 3), 3.0)), r"\[0, 1\]"),
        (lambda: temporal_consistency(np.zeros((2, 4, 4, 3), np.int32)), "dtype"),
        (lambda: geometric_deviation(REST[None], REST[:-1], FACES), "same V"),
        (lambda: geometric_deviation(REST[None], REST, FACES + 5), "outside"),
        (lambda: geometric_deviation(REST[None], REST, FACES.astype(float)), "integer"),
        (lambda: geometric_deviation(REST, REST, FACES), r"\(N, V, 2\)"),
    ],
)
def test_shape_validation(call: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        call()  # type: ignore[operator]


def test_gd_rejects_degenerate_rest_edge() -> None:
    rest = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])
    with pytest.raises(ValueError, match="zero-length edge"):
        geometric_deviation(rest[None], rest, np.array([[0, 1, 2]]))
