"""Measurements of a rig's chains for labelling: length, width, direction, place on the body.

Everything here is geometry; :mod:`flexiclip.rig.part_rules` turns it into
labels. Widths need the silhouette: a ``(H, W)`` boolean mask covering the
same square canvas as the keypoints (``H`` need not equal the canvas side;
keypoints are scaled by ``W / size``).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace

import numpy as np

from flexiclip.rig.limb_chains import Limb, limb_chains, skeleton_adjacency

__all__ = ["WIDTH_FROM", "BodyFrame", "ChainInfo", "body_frame", "chain_infos", "merge_forks"]

#: Widths are sampled on the outer part of a chain, from at least this fraction
#: of its length (the inner part sits in the torso, whose width says nothing of the limb).
WIDTH_FROM: float = 0.35
_SAMPLES: int = 12


@dataclass(frozen=True)
class BodyFrame:
    """Centre, principal axis and size of the figure.

    Attributes
    ----------
    centre : np.ndarray
        ``(2,)`` centroid of the silhouette (of the keypoints without one).
    axis : np.ndarray
        ``(2,)`` unit principal axis (sign arbitrary).
    elongation : float
        Ratio of the spreads along and across the axis (``>= 1``).
    size : float
        Diagonal of the keypoints' and silhouette's bounding box, canvas pixels.
    max_width : float or None
        Largest half-width (distance to the outline) inside the silhouette, pixels.
    """

    centre: np.ndarray
    axis: np.ndarray
    elongation: float
    size: float
    max_width: float | None


@dataclass(frozen=True)
class ChainInfo:
    """One limb chain and its measurements.

    Attributes
    ----------
    limb : Limb
        ``base`` keypoint and ``chain`` (base outwards).
    length : float
        Polyline length base → … → tip, pixels.
    base_point, tip_point : np.ndarray
        ``(2,)`` each.
    direction : np.ndarray
        ``(2,)`` unit vector base → tip (zero for a degenerate chain).
    width : float or None
        Median half-width along the outer part of the chain (``None`` without a mask).
    peak_width : float or None
        Radius of the largest disc inside the silhouette near the outer part of
        the chain: a head is a wide blob at the end of a chain.
    area : float or None
        Silhouette area (canvas px²) nearer to the outer part of this chain's
        bones than to any other bone of the rig: the mass of the part.
    detached : bool
        The tip lies on a piece of the silhouette apart from its largest piece
        (steam above a cup joined to it only by the rig).
    """

    limb: Limb
    length: float
    base_point: np.ndarray
    tip_point: np.ndarray
    direction: np.ndarray
    width: float | None
    peak_width: float | None
    area: float | None = None
    detached: bool = False

    @property
    def chain(self) -> tuple[int, ...]:
        return self.limb.chain

    @property
    def base(self) -> int:
        return self.limb.base


def _distance_map(mask: np.ndarray | None) -> np.ndarray | None:
    if mask is None:
        return None
    m = np.asarray(mask, dtype=bool)
    from scipy import ndimage  # here, not at module level: ~0.25 s that stored labels never need

    return ndimage.distance_transform_edt(np.pad(m, 1))[1:-1, 1:-1] if m.any() else None


def body_frame(keypoints: np.ndarray, mask: np.ndarray | None = None, scale: float = 1.0) -> BodyFrame:
    """The figure's :class:`BodyFrame` from its silhouette, else its keypoints.

    Parameters
    ----------
    keypoints : np.ndarray
        ``(M, 2)`` canvas pixels.
    mask : np.ndarray, optional
        ``(H, W)`` bool silhouette.
    scale : float
        Mask pixels per canvas pixel.
    """
    kp = np.asarray(keypoints, dtype=np.float64)
    edt = _distance_map(mask)
    if edt is not None:
        rows, cols = np.nonzero(np.asarray(mask, dtype=bool))
        pts = (np.stack([cols, rows], 1) + 0.5) / scale
        step = max(1, pts.shape[0] // 20000)
        pts = pts[::step]
        max_width = float(edt.max()) / scale
    else:
        pts, max_width = kp, None
    centre = pts.mean(0)
    if pts.shape[0] >= 2:
        evals, evecs = np.linalg.eigh(np.cov((pts - centre).T) + 1e-9 * np.eye(2))
        axis = evecs[:, 1]
        elongation = float(np.sqrt(max(evals[1], 1e-12) / max(evals[0], 1e-12)))
    else:
        axis, elongation = np.array([0.0, 1.0]), 1.0
    both = np.vstack([pts, kp])
    size = float(np.hypot(*(both.max(0) - both.min(0)))) or 1.0
    return BodyFrame(centre=centre, axis=axis, elongation=elongation, size=size, max_width=max_width)


def _polyline(kp: np.ndarray, limb: Limb) -> np.ndarray:
    return kp[[limb.base, *limb.chain]]


def _pixel(edt: np.ndarray, pts: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, cols)`` of the mask pixels under ``(K, 2)`` canvas points."""
    h, w = edt.shape
    return (np.clip((pts[:, 1] * scale).astype(int), 0, h - 1), np.clip((pts[:, 0] * scale).astype(int), 0, w - 1))


def _blob(edt: np.ndarray, row: int, col: int) -> float:
    """Largest half-width within the disc of the local half-width around a pixel (mask px).

    A chain that passes off-centre through a head still finds the head's
    inscribed disc, while a thin limb finds only its own width.
    """
    r = int(np.ceil(edt[row, col]))
    if r <= 0:
        return 0.0
    window = edt[max(row - r, 0):row + r + 1, max(col - r, 0):col + r + 1]
    return float(window.max())


def _start(edt: np.ndarray, line: np.ndarray, scale: float) -> float:
    """Arclength where the outer part of the chain ``line`` ``(K, 2)`` begins (see :func:`_widths`)."""
    length = float(np.hypot(*np.diff(line, axis=0).T).sum())
    r0, c0 = _pixel(edt, line[:1], scale)
    return min(max(WIDTH_FROM * length, float(edt[r0[0], c0[0]]) / scale), 0.8 * length)


def _widths(edt: np.ndarray, line: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Half-widths and blob radii (canvas px) at :data:`_SAMPLES` points on the outer part of ``line``.

    ``line`` is ``(K, 2)``, base first. The outer part starts at
    :data:`WIDTH_FROM` of the length, or further out where the base sits in a
    thick torso: past the base's own half-width (the disc around the base is
    torso, not limb), up to 80 % of the length.
    """
    seg = np.hypot(*np.diff(line, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if cum[-1] <= 0:
        return np.zeros(1), np.zeros(1)
    at = np.linspace(_start(edt, line, scale), cum[-1], _SAMPLES)
    rows, cols = _pixel(edt, np.stack([np.interp(at, cum, line[:, 0]), np.interp(at, cum, line[:, 1])], 1), scale)
    blobs = np.array([_blob(edt, r, c) for r, c in zip(rows, cols)])
    return edt[rows, cols] / scale, blobs / scale


def _segments(kp: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """``(S, 2, 2)`` every skeleton edge as a segment."""
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    return kp[e]


def _owners(pts: np.ndarray, segs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest segment of each ``(P, 2)`` point and the fraction along it of its projection."""
    a, d = segs[:, 0], segs[:, 1] - segs[:, 0]  # (S, 2)
    dd = np.maximum((d * d).sum(1), 1e-12)
    t = np.clip(((pts[:, None, :] - a[None]) * d[None]).sum(2) / dd[None], 0.0, 1.0)  # (P, S)
    near = a[None] + t[..., None] * d[None]
    dist = ((pts[:, None, :] - near) ** 2).sum(2)
    own = dist.argmin(1)
    return own, t[np.arange(pts.shape[0]), own]


def _areas(kp: np.ndarray, edges: np.ndarray, limbs: list[Limb], starts: list[float],
           mask: np.ndarray, scale: float) -> list[float]:
    """Area of each limb's outer part: silhouette pixels owned by its bones past ``starts`` (arclength)."""
    rows, cols = np.nonzero(mask)
    step = max(1, int(np.ceil(np.sqrt(rows.size / 20000.0))))
    keep = (rows % step == 0) & (cols % step == 0)
    pts = (np.stack([cols[keep], rows[keep]], 1) + 0.5) / scale
    pixel_area = (step / scale) ** 2
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    if pts.shape[0] == 0 or e.shape[0] == 0:
        return [0.0] * len(limbs)
    own, t = _owners(pts, _segments(kp, e))
    index = {(int(i), int(j)): n for n, (i, j) in enumerate(e)}
    out = []
    for limb, start in zip(limbs, starts):
        chain = [limb.base, *limb.chain]
        done, total = 0.0, 0.0
        for i, j in itertools.pairwise(chain):
            n = index.get((i, j), index.get((j, i)))
            seg = float(np.hypot(*(kp[j] - kp[i])))
            if n is not None:
                along = done + (t if (i, j) in index else 1.0 - t) * seg
                total += float(((own == n) & (along >= start)).sum())
            done += seg
        out.append(total * pixel_area)
    return out


def _detached(mask: np.ndarray, tips: np.ndarray, scale: float) -> list[bool]:
    """Whether each ``(K, 2)`` tip lies off the largest connected piece of ``mask`` (nearby pixels count).

    A piece across a narrow gap from the largest (:func:`~flexiclip.rig.near_pieces.near_pieces`:
    a head drawn apart from its neck) counts as the largest piece.
    """
    from flexiclip.rig.near_pieces import near_pieces

    pieces, main, near = near_pieces(mask)
    if pieces.max() <= 1:
        return [False] * tips.shape[0]
    body = np.isin(pieces, [main, *near])
    h, w = mask.shape
    r = max(1, round(3 * scale))
    out = []
    for x, y in tips * scale:
        c, rr = int(np.clip(x, 0, w - 1)), int(np.clip(y, 0, h - 1))
        window = (slice(max(rr - r, 0), rr + r + 1), slice(max(c - r, 0), c + r + 1))
        out.append(bool(pieces[window].any()) and not bool(body[window].any()))
    return out


def merge_forks(limbs: list[Limb], edges: np.ndarray, kp: np.ndarray) -> list[Limb]:
    """Join the one-keypoint twigs of a fork with the path leading to it into one branch.

    A junction whose neighbours are two one-keypoint leaf chains (a beak and a
    crest, two fingers, a claw's pincers) and one other keypoint is the end of
    a branch: the path from the next junction through it and its twigs become
    one limb, ordered from the base outwards with the farthest twig last. The
    twigs may be at most 1.5 times as long as the path (two legs forking from
    a hip are no twigs) and the branch must hold at most half the keypoints,
    so the body itself is never a branch.

    Parameters
    ----------
    limbs : list[Limb]
        From :func:`~flexiclip.rig.limb_chains.limb_chains`.
    edges : np.ndarray
        ``(E, 2)``.
    kp : np.ndarray
        ``(M, 2)`` keypoints.
    """
    adj = skeleton_adjacency(edges, kp.shape[0])
    twigs: dict[int, list[Limb]] = {}
    for limb in limbs:
        if len(limb.chain) == 1:
            twigs.setdefault(limb.base, []).append(limb)
    out, merged = list(limbs), set()
    for fork, its in twigs.items():
        others = adj[fork] - {t.chain[0] for t in its}
        if len(its) != 2 or len(adj[fork]) != 3 or len(others) != 1:
            continue
        path, prev, node = [fork], fork, next(iter(others))
        while len(adj[node]) == 2 and node not in path:
            path.append(node)
            (nxt,) = adj[node] - {prev}
            prev, node = node, nxt
        reach = sum(float(np.hypot(*(kp[a] - kp[b]))) for a, b in itertools.pairwise([node, *path[::-1]]))
        twig = max(float(np.hypot(*(kp[t.chain[0]] - kp[fork]))) for t in its)
        if len(adj[node]) < 3 or node in path or twig > 1.5 * reach or 2 * (len(path) + 2) > kp.shape[0]:
            continue
        ends = sorted((t.chain[0] for t in its), key=lambda k: float(np.hypot(*(kp[k] - kp[node]))))
        merged |= {id(t) for t in its}
        out.append(Limb(node, tuple(reversed(path)) + tuple(ends)))
    return [limb for limb in out if id(limb) not in merged]


def chain_infos(
    keypoints: np.ndarray, edges: np.ndarray, mask: np.ndarray | None = None, scale: float = 1.0,
) -> list[ChainInfo]:
    """Measure every limb chain of the skeleton (:func:`~flexiclip.rig.limb_chains.limb_chains`, forks merged).

    Parameters
    ----------
    keypoints : np.ndarray
        ``(M, 2)`` canvas pixels.
    edges : np.ndarray
        ``(E, 2)`` skeleton edges.
    mask : np.ndarray, optional
        ``(H, W)`` bool silhouette; widths are ``None`` without it.
    scale : float
        Mask pixels per canvas pixel.

    Returns
    -------
    list[ChainInfo]
        In :func:`limb_chains` order, merged forks (:func:`merge_forks`) last.
    """
    kp = np.asarray(keypoints, dtype=np.float64)
    edt = _distance_map(mask)
    out: list[ChainInfo] = []
    limbs = merge_forks(limb_chains(edges, kp.shape[0]), edges, kp)
    for limb in limbs:
        line = _polyline(kp, limb)
        length = float(np.hypot(*np.diff(line, axis=0).T).sum())
        d = line[-1] - line[0]
        n = float(np.hypot(*d))
        widths, blobs = _widths(edt, line, scale) if edt is not None else (None, None)
        out.append(ChainInfo(
            limb=limb, length=length, base_point=line[0], tip_point=line[-1],
            direction=d / n if n > 1e-9 else np.zeros(2),
            width=None if widths is None else float(np.median(widths)),
            peak_width=None if blobs is None else float(blobs.max()),
        ))
    if edt is not None and out:
        starts = [_start(edt, _polyline(kp, c.limb), scale) for c in out]
        m = np.asarray(mask, dtype=bool)
        areas = _areas(kp, edges, limbs, starts, m, scale)
        off = _detached(m, np.array([c.tip_point for c in out]), scale)
        out = [replace(c, area=a, detached=d) for c, a, d in zip(out, areas, off)]
    return out
