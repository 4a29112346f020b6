"""The clip's time grid: which moment of the motion each written frame shows.

One rule for every part that maps clip time ``t ∈ [0, 1]`` to frames (the Bézier
trajectories, the in-betweens of key poses, the built-in motions' beats, the pins):

* an open clip (it does not loop) runs from its first pose to its last one, and
  both are written: frame ``k`` of ``N`` shows ``t_k = k / (N − 1)``;
* a looping clip's frame ``N`` would be its frame ``0`` again, so the ``N`` frames
  written are ``0 … N − 1`` of one period, ``t_k = k / N``, and a player that repeats
  them shows no pose twice at the seam. A key pose at ``t = 1`` of a loop is the
  pose at ``t = 0``.

A key pose at time ``t`` is shown at frame :func:`key_frame_indices`, and
:func:`frame_params` gives every frame's ``t``, so that a key snapped to its frame
(``t = k / N`` or ``k / (N − 1)``) is reached exactly there.
"""

from __future__ import annotations

import numpy as np

__all__ = ["frame_params", "key_frame_indices", "key_frame_positions", "period_frames"]


def period_frames(num_frames: int, loop: bool) -> int:
    """Frame steps in the clip's ``t ∈ [0, 1]``: ``N`` for a loop, ``N − 1`` (at least 1) otherwise."""
    return max(int(num_frames) if loop else int(num_frames) - 1, 1)


def frame_params(num_frames: int, loop: bool = False) -> np.ndarray:
    """Clip time of every written frame.

    Parameters
    ----------
    num_frames : int
        ``N ≥ 1``.
    loop : bool
        ``True``: ``t_k = k / N`` (one period, frame ``N`` left out since it equals frame
        0); ``False``: ``t_k = k / (N − 1)`` (first and last poses both shown).

    Returns
    -------
    np.ndarray
        ``(N,)`` float64 in ``[0, 1]`` (``[0, 1)`` when looping); ``N = 1`` gives ``[0]``.

    Raises
    ------
    ValueError
        If ``N < 1``; the message gives the number it got.
    """
    n = int(num_frames)
    if n < 1:
        raise ValueError(f"num_frames must be at least 1, got {num_frames}")
    return np.arange(n, dtype=np.float64) / period_frames(n, loop)


def key_frame_positions(times: np.ndarray, num_frames: int, loop: bool = False) -> np.ndarray:
    """Frame positions ``round(t · P)`` of key times (``P`` = :func:`period_frames`), not wrapped.

    ``(K,)`` int64, rounded from the product in float64 (half to even) whatever the
    times' dtype. A loop's key at ``t = 1`` is at position ``N``, the next period's frame 0.
    """
    return np.rint(np.asarray(times, dtype=np.float64) * period_frames(num_frames, loop)).astype(np.int64)


def key_frame_indices(times: np.ndarray, num_frames: int, loop: bool = False) -> np.ndarray:
    """The written frame each key time falls on, ``(K,)`` int in ``[0, N)`` (not necessarily distinct).

    ``round(t (N − 1))`` for an open clip; ``round(t N) mod N`` for a loop (a key at
    ``t = 1`` falls on frame 0). Key times are in ``[0, 1]``; a one-frame clip shows
    every key on its frame 0.
    """
    n = max(int(num_frames), 1)
    pos = key_frame_positions(times, num_frames, loop)
    index: np.ndarray = pos % n if loop else np.minimum(pos, n - 1)  # (one open frame: P is 1, not N − 1 = 0)
    return index
