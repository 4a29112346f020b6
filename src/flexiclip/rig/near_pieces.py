"""Pieces of a silhouette that belong to the main one across a narrow gap (a head drawn apart from its neck).

Emoji sets draw many figures with the head apart from the body: OpenMoji's people leave
a gap of about 4 % of the canvas between the head's outline and the shoulders' (3.7 % at
256 px, 4.7 % at 128 px, where the half-covered pixels fall out). To a
viewer the head belongs to the body; to a skeleton it is another piece, so the body has
no head. :func:`near_pieces` finds such pieces: large enough, compact as a head is, and
within ``gap × size`` of the largest piece (a teacup's thin steam wisps stay apart).
:func:`bridge_near_pieces` joins each to the largest with a straight band between their
nearest pixels, so that the skeleton runs on from the body into it.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

__all__ = ["NEAR_GAP", "NEAR_MIN_AREA", "NEAR_MIN_ROUNDNESS", "bridge_near_pieces", "near_pieces"]

#: Largest gap to the largest piece, as a fraction of the mask's side.
NEAR_GAP = 0.06
#: Smallest piece joined, as a fraction of the drawn area (specks and motion lines stay apart).
NEAR_MIN_AREA = 0.02
#: Smallest ratio of a joined piece's bounding-box sides (short side over long side): a head
#: is round (OpenMoji's 0.8–1.0), steam and motion lines are thin (a teacup's wisps 0.15).
NEAR_MIN_ROUNDNESS = 0.5


def near_pieces(mask: np.ndarray, gap: float = NEAR_GAP, min_area: float = NEAR_MIN_AREA
                ) -> tuple[np.ndarray, int, list[int]]:
    """The connected pieces of ``mask`` and which of them lie near the largest.

    Parameters
    ----------
    mask : np.ndarray
        ``(H, W)`` bool silhouette.
    gap : float
        Largest distance, in units of ``max(H, W)``, between a piece's pixels and the largest
        piece's.
    min_area : float
        Smallest piece area, as a fraction of ``mask.sum()``.

    Returns
    -------
    labels : np.ndarray
        ``(H, W)`` int piece of each pixel (0: background; 8-connected).
    main : int
        Label of the largest piece (0 for an empty mask).
    near : list[int]
        Labels of the other pieces at least ``min_area`` large, with bounding-box sides in a
        ratio of at least :data:`NEAR_MIN_ROUNDNESS`, within ``gap`` of the largest.
    """
    labels, main, near, _, _ = _near(mask, gap, min_area, False)
    return labels, main, near


def _near(mask: np.ndarray, gap: float, min_area: float, indices: bool
          ) -> tuple[np.ndarray, int, list[int], np.ndarray | None, np.ndarray | None]:
    """:func:`near_pieces`, with the distance to the largest piece ``(H, W)`` and, if ``indices``,
    each pixel's nearest pixel of it ``(2, H, W)`` (one distance transform for both)."""
    m = np.asarray(mask, dtype=bool)
    labels: np.ndarray
    labels, n = ndimage.label(m, structure=np.ones((3, 3)))
    if n == 0:
        return labels, 0, [], None, None
    areas = np.bincount(labels.ravel())
    main = int(np.argmax(areas[1:])) + 1
    if n == 1:
        return labels, main, [], None, None
    found = ndimage.distance_transform_edt(labels != main, return_indices=indices)
    distance, nearest_pixel = found if indices else (found, None)
    limit = gap * max(m.shape)
    nearest = ndimage.minimum(distance, labels, index=np.arange(1, n + 1))
    boxes = ndimage.find_objects(labels)
    near = []
    for k in range(1, n + 1):
        if k == main or areas[k] < min_area * m.sum() or nearest[k - 1] > limit:
            continue
        h, w = (sl.stop - sl.start for sl in boxes[k - 1])
        if min(h, w) >= NEAR_MIN_ROUNDNESS * max(h, w):
            near.append(k)
    return labels, main, near, distance, nearest_pixel


def bridge_near_pieces(mask: np.ndarray, gap: float = NEAR_GAP, min_area: float = NEAR_MIN_AREA,
                       width: float = 2.0) -> np.ndarray:
    """``mask`` with each near piece (:func:`near_pieces`) joined to the largest by a band.

    The band runs between the two pieces' nearest pixels, ``width`` pixels wide.

    Parameters
    ----------
    mask : np.ndarray
        ``(H, W)`` bool silhouette.
    gap, min_area : float
        As :func:`near_pieces`.
    width : float
        Band width in pixels.

    Returns
    -------
    np.ndarray
        ``(H, W)`` bool, a copy.
    """
    out: np.ndarray = np.array(mask, dtype=bool)
    labels, _, near, distance, nearest_pixel = _near(out, gap, min_area, True)
    if not near:
        return out
    assert distance is not None and nearest_pixel is not None
    iy, ix = nearest_pixel
    h, w = out.shape
    yy, xx = np.mgrid[0:h, 0:w]
    for k in near:
        inside = np.flatnonzero(labels.ravel() == k)
        start = inside[np.argmin(distance.ravel()[inside])]
        a = np.array(divmod(int(start), w), dtype=np.float64)  # (row, col) on the piece
        b = np.array([iy.ravel()[start], ix.ravel()[start]], dtype=np.float64)  # nearest main pixel
        d = b - a
        length = float(np.hypot(*d))
        t = np.clip(((yy - a[0]) * d[0] + (xx - a[1]) * d[1]) / max(length**2, 1e-12), 0.0, 1.0)
        off = np.hypot(yy - (a[0] + t * d[0]), xx - (a[1] + t * d[1]))
        out |= off <= width / 2.0
    return out
