"""near_pieces: a head drawn apart from its neck belongs to the body; steam, specks and far pieces do not."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from flexiclip.rig.auto_rig import auto_rig
from flexiclip.rig.body_labels import body_of
from flexiclip.rig.near_pieces import NEAR_GAP, bridge_near_pieces, near_pieces

N = 128


def _segment(mask: np.ndarray, a: tuple[float, float], b: tuple[float, float], radius: float) -> None:
    yy, xx = np.mgrid[0:N, 0:N]
    p, d = np.array(a, dtype=float), np.subtract(b, a).astype(float)
    t = np.clip(((xx - p[0]) * d[0] + (yy - p[1]) * d[1]) / (d @ d), 0.0, 1.0)
    mask |= np.hypot(xx - p[0] - t * d[0], yy - p[1] - t * d[1]) <= radius


def _disc(mask: np.ndarray, centre: tuple[float, float], radius: float) -> None:
    _segment(mask, centre, (centre[0] + 1e-6, centre[1]), radius)


def stick_figure(gap: float) -> np.ndarray:
    """``(N, N)`` bool: a front-view stick figure whose head floats ``gap`` px above the neck."""
    m = np.zeros((N, N), dtype=bool)
    for a, b in [((64, 40), (64, 80)), ((64, 44), (36, 66)), ((64, 44), (92, 66)), ((64, 80), (48, 118)),
                 ((64, 80), (80, 118))]:
        _segment(m, a, b, 4.0)
    _disc(m, (64, 40 - 4 - gap - 11), 11.0)  # the neck's top is y = 36
    return m


def test_a_round_piece_across_a_narrow_gap_is_near_and_bridged_into_one() -> None:
    mask = stick_figure(gap=4.0)
    labels, main, near = near_pieces(mask)
    assert labels.max() == 2 and len(near) == 1 and near[0] != main
    head = labels == near[0]
    assert head[:20].any() and not head[40:].any()  # the disc on top
    bridged = bridge_near_pieces(mask)
    assert ndimage.label(bridged, structure=np.ones((3, 3)))[1] == 1
    assert (bridged & ~mask).sum() < 4.0 * 6  # a narrow band across the gap, nothing more
    assert (bridged | mask).sum() == bridged.sum()  # the drawing itself is kept


def test_far_thin_and_tiny_pieces_stay_apart() -> None:
    far = stick_figure(gap=NEAR_GAP * N + 3.0)
    assert near_pieces(far)[2] == []
    steam = stick_figure(gap=4.0)
    steam[:34] = False  # the head goes; a thin wisp takes its place, as over a teacup
    _segment(steam, (64, 4), (66, 28), 2.0)
    assert near_pieces(steam)[2] == []
    speck = stick_figure(gap=4.0)
    speck[:34] = False
    _disc(speck, (64, 28), 1.5)
    assert near_pieces(speck)[2] == []
    np.testing.assert_array_equal(bridge_near_pieces(steam), steam)


def test_a_floating_head_is_the_head_of_an_automatic_rig() -> None:
    # before: the head was a keypoint of its own piece, and the body a headless "octopus"
    mask = stick_figure(gap=4.0)
    rig = auto_rig(mask.astype(np.float32), N)
    body = body_of(rig, mask=mask, size=N)
    head = body.part("head")
    assert head is not None and body.kind == "human"
    tip = rig.keypoints[head.tip]
    assert tip[1] < 36  # in the disc, above the neck
    arms, legs = body.find("arm"), body.find("leg")
    assert len(arms) == 2 and len(legs) == 2
