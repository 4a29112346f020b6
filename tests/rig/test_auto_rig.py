"""Automatic rig from a silhouette (medial-axis skeleton)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
import resvg_py
from PIL import Image
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from flexiclip.errors import InputError, MeshError
from flexiclip.rig.auto_rig import AutoRigConfig, auto_rig
from flexiclip.rig.rig import Rig
from flexiclip.rig.validate import validate_rig

from tests._support.cliparts import BUNDLED, CLIPARTS, ClipartCase

SIZE, SS = 256, 4
H = SIZE * SS


def _render_alpha(svg: Path) -> np.ndarray:
    png = resvg_py.svg_to_bytes(svg_path=str(svg), width=H, height=H)
    return np.asarray(Image.open(io.BytesIO(bytes(png))).convert("RGBA"), dtype=np.float64)[..., 3] / 255.0




def _grid() -> tuple[np.ndarray, np.ndarray]:
    yy, xx = np.mgrid[0:H, 0:H] + 0.5
    return xx, yy


def _pixels(rig: Rig, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s = alpha.shape[0] / SIZE
    return (rig.keypoints[:, 1] * s).astype(int), (rig.keypoints[:, 0] * s).astype(int)


def _check(rig: Rig, alpha: np.ndarray, lo: int = 5, hi: int = 16, min_fraction: float = 0.005) -> np.ndarray:
    """Shared properties; returns the component label of every keypoint."""
    validate_rig(rig, SIZE, 0)  # finite, on the canvas, distinct, edges in range, no self-loops
    assert rig.source == "auto" and rig.layers == []
    assert lo <= rig.num_keypoints <= hi
    rows, cols = _pixels(rig, alpha)
    assert (alpha[rows, cols] > 0.5).all(), "a keypoint lies outside the silhouette"
    lab, n = ndimage.label(alpha > 0.5, structure=np.ones((3, 3)))
    comp = lab[rows, cols]
    # no edge joins two components, and the keypoints of each component are connected
    assert all(comp[i] == comp[j] for i, j in rig.edges)
    m = rig.num_keypoints
    g = coo_matrix((np.ones(len(rig.edges)), (rig.edges[:, 0], rig.edges[:, 1])), shape=(m, m))
    n_graph, graph_label = connected_components(g, directed=False)
    assert n_graph == len(set(comp.tolist()))
    for c in set(comp.tolist()):
        assert len(set(graph_label[comp == c].tolist())) == 1
    # every component that is not a speck gets keypoints (up to hi components)
    areas = np.bincount(lab.ravel())[1:]
    big = [k + 1 for k in np.argsort(-areas) if areas[k] >= min_fraction * areas.sum()][:hi]
    assert set(big) <= set(comp.tolist())
    return comp


@pytest.mark.parametrize("case", CLIPARTS, ids=str)
def test_auto_rig_on_cliparts(case: ClipartCase) -> None:
    alpha = _render_alpha(case.svg)
    rig = auto_rig(alpha, SIZE)
    comp = _check(rig, alpha)
    assert len(rig.edges) >= rig.num_keypoints - len(set(comp.tolist()))  # each component's graph is connected
    again = auto_rig(alpha, SIZE)
    np.testing.assert_array_equal(again.keypoints, rig.keypoints)  # deterministic order
    np.testing.assert_array_equal(again.edges, rig.edges)


@pytest.mark.parametrize("name", ["girl", "robot"])
def test_auto_rig_spreads_over_the_figure(name: str) -> None:
    # a standing figure: keypoints reach both the top and the bottom of the drawing
    alpha = _render_alpha(BUNDLED[name].svg)
    rig = auto_rig(alpha, SIZE)
    ys = np.nonzero(alpha > 0.5)[0] / SS
    span = ys.max() - ys.min()
    assert rig.keypoints[:, 1].min() < ys.min() + 0.2 * span
    assert rig.keypoints[:, 1].max() > ys.max() - 0.2 * span


def test_auto_rig_ellipse_blob() -> None:
    xx, yy = _grid()
    alpha = ((((xx - 512) / 400) ** 2 + ((yy - 512) / 200) ** 2) < 1).astype(np.float32)
    rig = auto_rig(alpha, SIZE)
    _check(rig, alpha)
    # keypoints follow the long axis of the ellipse
    assert np.ptp(rig.keypoints[:, 0]) > 3 * np.ptp(rig.keypoints[:, 1])


def test_auto_rig_disc_and_ring() -> None:
    xx, yy = _grid()
    r = np.hypot(xx - 512, yy - 512)
    disc = (r < 300).astype(float)  # skeleton is a single point: sampling fallback
    _check(auto_rig(disc, SIZE), disc)
    ring = ((r < 400) & (r > 250)).astype(float)  # skeleton is a loop: no self-loop edge
    rig = auto_rig(ring, SIZE)
    _check(rig, ring)
    assert len(rig.edges) >= rig.num_keypoints  # the loop is kept as a cycle


def test_auto_rig_two_blobs() -> None:
    xx, yy = _grid()
    alpha = (
        ((((xx - 300) / 150) ** 2 + ((yy - 500) / 250) ** 2) < 1)
        | ((((xx - 760) / 120) ** 2 + ((yy - 400) / 120) ** 2) < 1)
    ).astype(float)
    comp = _check(auto_rig(alpha, SIZE), alpha)
    assert len(set(comp.tolist())) == 2


def test_auto_rig_many_components_caps_count() -> None:
    xx, yy = _grid()
    alpha = np.zeros((H, H))
    for i in range(5):
        for j in range(5):
            alpha[(xx - 100 - 200 * i) ** 2 + (yy - 100 - 200 * j) ** 2 < 60**2] = 1.0
    rig = auto_rig(alpha, SIZE)
    validate_rig(rig, SIZE, 0)
    assert rig.num_keypoints == 16
    rows, cols = _pixels(rig, alpha)
    lab, _ = ndimage.label(alpha > 0.5)
    assert len(set(lab[rows, cols].tolist())) == 16  # one keypoint in each of 16 components


def test_auto_rig_config_bounds() -> None:
    alpha = _render_alpha(BUNDLED["robot"].svg)
    few = auto_rig(alpha, SIZE, AutoRigConfig(min_keypoints=3, max_keypoints=6))
    _check(few, alpha, lo=3, hi=6)
    xx, yy = _grid()
    ell = ((((xx - 512) / 400) ** 2 + ((yy - 512) / 200) ** 2) < 1).astype(float)
    many = auto_rig(ell, SIZE, AutoRigConfig(min_keypoints=10, max_keypoints=12))
    _check(many, ell, lo=10, hi=12)


def test_auto_rig_texture_resolution_independent() -> None:
    xx, yy = _grid()
    ell = ((((xx - 512) / 400) ** 2 + ((yy - 512) / 200) ** 2) < 1).astype(float)
    fine, coarse = auto_rig(ell, SIZE), auto_rig(ell[::4, ::4], SIZE)  # supersample 4 and 1
    assert fine.num_keypoints == coarse.num_keypoints
    assert np.abs(fine.keypoints - coarse.keypoints).max() < 0.05 * SIZE  # skeleton tips move a few px
    odd = ell[:1000, :1000]  # not a multiple of the canvas size: resampled
    _check(auto_rig(odd, SIZE), odd)


def test_auto_rig_errors() -> None:
    with pytest.raises(MeshError, match="silhouette is empty"):
        auto_rig(np.zeros((H, H)), SIZE)
    with pytest.raises(MeshError, match="silhouette is empty"):
        auto_rig(np.full((H, H), 0.3), SIZE)  # faint everywhere: below the threshold
    with pytest.raises(InputError, match="finite"):
        auto_rig(np.ones((8, 8, 4)), SIZE)
    with pytest.raises(InputError, match="finite"):
        auto_rig(np.full((8, 8), np.nan), SIZE)
