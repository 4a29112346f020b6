"""Which chains of a rig form left/right pairs, in a body frame with a given up.

Two chains pair when they are alike (length, and with a silhouette width and
area) and either mirror each other across the body axis (their roots or their
tips) or run side by side from nearby bases (two wings seen from the side).
"""

from __future__ import annotations

import numpy as np

from flexiclip.rig.chain_features import BodyFrame, ChainInfo

__all__ = ["MIN_PAIR", "UpFrame", "best_pairs", "pair_score", "similarity", "twins"]

#: Lowest pair score (similarity plus symmetry) that makes a pair.
MIN_PAIR = 0.9


class UpFrame:
    """Heights along ``up`` and across coordinates along ``(-up_y, up_x)`` about the body centre.

    Parameters
    ----------
    up : np.ndarray
        ``(2,)`` unit vector (canvas y down).
    frame : BodyFrame
        The figure's centre.
    keypoints : np.ndarray
        ``(M, 2)``; their height range is ``low``..``high``.
    """

    def __init__(self, up: np.ndarray, frame: BodyFrame, keypoints: np.ndarray) -> None:
        self.up, self.across = up, np.array([-up[1], up[0]])
        self.centre = frame.centre
        self.size = frame.size
        self.max_width = frame.max_width
        h = (keypoints - self.centre) @ up
        self.low, self.high = float(h.min()), float(h.max())
        self.height = max(self.high - self.low, 1e-6)

    def h(self, p: np.ndarray) -> float:
        """Height of ``(2,)`` point ``p`` above the centre."""
        return float((p - self.centre) @ self.up)

    def x(self, p: np.ndarray) -> float:
        """Across coordinate of ``p`` (positive: the character's left in a front view)."""
        return float((p - self.centre) @ self.across)


def _ratio(a: float | None, b: float | None) -> float:
    if a is None or b is None:
        return 1.0
    return min(a, b) / max(a, b, 1e-9)


def similarity(a: ChainInfo, b: ChainInfo) -> float:
    """Likeness in ``[0, 1]``: the length ratio, capped by the end-width and area ratios (with 0.25 slack).

    The end width (``peak_width``) is used rather than the median width: a
    polyline through a curved limb leaves the silhouette, where the width is 0.
    """
    return min(_ratio(a.length, b.length), _ratio(a.peak_width, b.peak_width) + 0.25, _ratio(a.area, b.area) + 0.25)


def twins(a: ChainInfo, b: ChainInfo) -> bool:
    """Alike enough to be two of a kind (two wings), not a head and something else."""
    return (_ratio(a.length, b.length) >= 0.75 and _ratio(a.area, b.area) >= 0.65
            and _ratio(a.peak_width, b.peak_width) >= 0.75)


def _mirror(pa: np.ndarray, pb: np.ndarray, f: UpFrame, max_dh: float) -> float:
    """How well two points mirror each other across the body axis (``<= 1``; 0 when not at all)."""
    xa, xb = f.x(pa), f.x(pb)
    dh = abs(f.h(pa) - f.h(pb)) / f.height
    if xa * xb >= 0 or dh > max_dh:
        return 0.0
    return 1.0 - abs(xa + xb) / (abs(xa) + abs(xb)) - dh


def pair_score(a: ChainInfo, b: ChainInfo, f: UpFrame, kp: np.ndarray) -> float:
    """Similarity plus the better of mirror symmetry (roots or tips) and a side-by-side run; 0 if unalike.

    The root of a chain is its first keypoint (the shoulder of an arm hung
    from the neck), so arms in different poses still mirror at the shoulders.
    """
    sim = similarity(a, b)
    if sim < 0.5:
        return 0.0
    mirror = max(0.9 * _mirror(kp[a.chain[0]], kp[b.chain[0]], f, 0.15), _mirror(a.tip_point, b.tip_point, f, 0.35))
    parallel = 0.0
    cos = float(a.direction @ b.direction)
    if cos >= 0.8 and np.hypot(*(a.base_point - b.base_point)) <= 0.15 * f.size:
        parallel = 0.8 * cos - abs(f.h(a.tip_point) - f.h(b.tip_point)) / f.height
    return sim + max(mirror, parallel)


def best_pairs(ids: list[int], infos: list[ChainInfo], f: UpFrame, kp: np.ndarray) -> list[tuple[int, int]]:
    """Greedy best pairs among chains ``ids`` scoring at least :data:`MIN_PAIR`, best first."""
    scored = sorted(((pair_score(infos[i], infos[j], f, kp), i, j) for n, i in enumerate(ids) for j in ids[n + 1:]),
                    reverse=True)
    used: set[int] = set()
    out: list[tuple[int, int]] = []
    for s, i, j in scored:
        if s >= MIN_PAIR and i not in used and j not in used:
            used |= {i, j}
            out.append((i, j))
    return out
