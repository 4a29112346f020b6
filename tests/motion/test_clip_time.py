"""The clip's time grid: open clips show both ends, loops one period without a duplicate seam frame."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from flexiclip.guidance.keyframes import interpolate_poses
from flexiclip.motion.bezier import frame_times
from flexiclip.motion.clip_time import frame_params, key_frame_indices, key_frame_positions


@pytest.mark.parametrize("n", [2, 5, 24])
def test_open_clips_show_both_ends_and_loops_leave_out_frame_n(n: int) -> None:
    open_t = frame_params(n, loop=False)
    assert open_t[0] == 0 and open_t[-1] == 1 and len(open_t) == n
    loop_t = frame_params(n, loop=True)
    np.testing.assert_allclose(loop_t, np.arange(n) / n)
    assert loop_t[-1] < 1  # frame N (t = 1) would be frame 0 again: not written
    # the spacing across the seam (last frame -> next period's frame 0) equals every other step
    np.testing.assert_allclose(np.diff(np.append(loop_t, 1.0)), 1.0 / n)


def test_key_frames_of_a_loop_wrap_t1_onto_frame_0() -> None:
    times = np.array([0.0, 0.25, 0.5, 1.0])
    assert key_frame_indices(times, 8, loop=False).tolist() == [0, 2, 4, 7]
    assert key_frame_indices(times, 8, loop=True).tolist() == [0, 2, 4, 0]
    assert key_frame_positions(times, 8, loop=True).tolist() == [0, 2, 4, 8]
    # the Bézier grid of a multi-segment loop and the in-betweens use the same times
    torch.testing.assert_close(frame_times(8, looping=False, dtype=torch.float64),
                               torch.as_tensor(frame_params(8, False)))


def test_a_looping_clip_has_no_hold_at_its_seam_and_hits_its_keys() -> None:
    """The seam: frame N − 1 leads into frame 0 as any frame into the next; no frame shows twice."""
    rest = np.array([[10.0, 10.0], [20.0, 10.0]])
    up = rest + [0.0, -6.0]
    times, poses = np.array([0.0, 0.5, 1.0]), np.stack([rest, up, rest])
    n = 12
    out = interpolate_poses(times, poses, n, loop=True)
    np.testing.assert_allclose(out[0], rest, atol=1e-12)
    np.testing.assert_allclose(out[6], up, atol=1e-12)  # the key at t = 0.5 is frame 6 = N / 2, exactly
    steps = [np.abs(out[(k + 1) % n] - out[k]).max() for k in range(n)]
    assert min(steps) > 1e-6  # no two consecutive frames equal, the seam (k = N − 1 -> 0) included
    np.testing.assert_allclose(out[-1], out[1], atol=1e-9)  # symmetric about the seam: frame −1 mirrors frame 1


def test_defaults_are_the_open_clip() -> None:
    times = np.array([0.0, 0.3, 0.5, 1.0])
    assert np.array_equal(frame_params(5), frame_params(5, loop=False))
    assert key_frame_positions(times, 5).tolist() == [0, 1, 2, 4]  # round(t · 4), half to even
    assert key_frame_indices(times, 5).tolist() == [0, 1, 2, 4]


def test_one_frame_clips_show_every_key_on_frame_0() -> None:
    for loop in (False, True):
        assert frame_params(1, loop).tolist() == [0.0]
        assert key_frame_indices(np.array([0.0, 0.5, 0.7, 1.0]), 1, loop).tolist() == [0, 0, 0, 0]
    with pytest.raises(ValueError, match="^num_frames must be at least 1, got 0$"):
        frame_params(0)


def test_key_positions_are_int64_rounded_in_float64() -> None:
    pos = key_frame_positions(np.array([0.0, 0.5, 1.0]), 9, loop=True)
    assert pos.dtype == np.int64 and pos.tolist() == [0, 4, 9]  # 4.5 rounds to even; t = 1 is position N
    # float32 0.1 is 0.10000000149...: five steps of it are just over half a frame, so frame 1;
    # multiplied in float32 the product would round to 0.5 exactly, and to frame 0
    assert key_frame_positions(np.array([0.1], dtype=np.float32), 6).tolist() == [1]
    assert key_frame_indices(np.array([0.1], dtype=np.float32), 6).tolist() == [1]
