"""AniClipart human rigs get exact names: the UniPose/COCO layout matched by structure."""

from __future__ import annotations

import numpy as np
import pytest

from flexiclip.rig.aniclipart import read_keypoint_svg, read_skeleton_txt
from flexiclip.rig.body_labels import body_from_labels, body_of
from flexiclip.rig.human_template import COCO_EDGES, COCO_NAMES, match_human_template
from flexiclip.rig.rig import Rig

from tests._support.cliparts import SHARED_CLIPARTS

#: An upright front-view figure in the COCO order (the character's left on the viewer's right).
FRONT = np.array([
    [128, 40], [150, 80], [106, 80], [160, 120], [96, 120], [165, 160], [91, 160],
    [142, 150], [114, 150], [145, 195], [111, 195], [147, 240], [109, 240],
], dtype=np.float64)


def _aniclipart(name: str) -> Rig:
    folder = SHARED_CLIPARTS / name
    if not (folder / f"{name}_keypoint_scaled.svg").is_file():
        pytest.skip(f"shared clipart {name} not found at {folder}")
    kp = read_keypoint_svg(folder / f"{name}_keypoint_scaled.svg", 256)
    return Rig(kp, read_skeleton_txt(folder / f"{name}_skeleton.txt", kp.shape[0]), [], "aniclipart")


def _part(body, label, side=None):
    found = body.find(label, side)
    assert len(found) == 1, (label, side, body.parts)
    return found[0]


@pytest.mark.parametrize("name", ["man_jump", "man_rap", "woman_wave"])
def test_aniclipart_humans_in_coco_order_get_the_coco_names(name: str) -> None:
    body = body_of(_aniclipart(name))
    assert body.source == "template" and body.kind == "human" and body.confident
    assert body.names == COCO_NAMES
    assert (body.view, body.orientation) == ("front", "upright")
    head = _part(body, "head")
    assert head.chain == (0,) and head.base == (1, 2)  # the neck: midway between the shoulders
    assert body.neck == (1, 2) and body.hips == (7, 8)
    assert _part(body, "arm", "left").chain == (3, 5) and _part(body, "arm", "left").base == (1,)
    assert _part(body, "arm", "right").chain == (4, 6)
    assert _part(body, "leg", "left").chain == (9, 11) and _part(body, "leg", "right").chain == (10, 12)
    up = np.array(body.up)
    assert abs(np.hypot(*up) - 1) < 1e-9 and up[1] < -0.9


def test_man_dance_lacks_an_elbow_and_still_matches_by_structure() -> None:
    body = body_of(_aniclipart("man_dance"))  # 12 points: COCO without the left elbow, renumbered
    assert body.source == "template" and body.kind == "human"
    assert body.names == ("head", "left_shoulder", "right_shoulder", "right_elbow", "left_wrist", "right_wrist",
                          "left_hip", "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle")
    assert _part(body, "arm", "left").chain == (4,) and _part(body, "arm", "right").chain == (3, 5)
    assert _part(body, "head").base == (1, 2)
    assert body.view == "front"


@pytest.mark.parametrize("name", ["bat2", "dolphin2"])
def test_animals_do_not_match_the_human_template(name: str) -> None:
    rig = _aniclipart(name)
    assert match_human_template(rig.keypoints, rig.edges) is None


def test_structure_not_numbering_decides_the_names() -> None:
    perm = np.random.default_rng(0).permutation(13)  # new index of each COCO point
    kp = np.empty_like(FRONT)
    kp[perm] = FRONT
    edges = np.array([[perm[a], perm[b]] for a, b in COCO_EDGES])
    body = match_human_template(kp, edges)
    assert body is not None
    assert [body.names[perm[i]] for i in range(13)] == list(COCO_NAMES)  # sides from the geometry: front view
    assert body.view == "front"


def test_file_names_are_kept_and_a_mirrored_figure_is_seen_from_the_back() -> None:
    mirrored = FRONT * [-1, 1] + [256, 0]  # the file's left points now lie on the viewer's left
    body = match_human_template(mirrored, np.array(COCO_EDGES))
    assert body is not None and body.names == COCO_NAMES and body.view == "back"
    assert match_human_template(FRONT, np.array(COCO_EDGES)).view == "front"  # type: ignore[union-attr]


def test_shoulders_and_hips_that_coincide_across_the_body_are_a_side_view() -> None:
    side = FRONT.copy()
    side[:, 0] = 128 + (side[:, 0] - 128) * 0.1
    body = match_human_template(side, np.array(COCO_EDGES))
    assert body is not None and body.view == "side"


def test_an_upside_down_figure_is_inverted_and_up_points_from_hips_to_shoulders() -> None:
    body = match_human_template(FRONT * [1, -1] + [0, 280], np.array(COCO_EDGES))
    assert body is not None and body.orientation == "inverted" and body.up[1] > 0.9
    lying = match_human_template(FRONT[:, ::-1].copy(), np.array(COCO_EDGES))
    assert lying is not None and lying.orientation == "lying"


def test_stored_template_labels_give_the_same_view_and_up() -> None:
    body = match_human_template(FRONT, np.array(COCO_EDGES))
    assert body is not None
    again = body_from_labels(FRONT, list(body.parts), list(body.names))
    assert (again.view, again.orientation, again.kind) == (body.view, body.orientation, body.kind)
    assert np.allclose(again.up, body.up)


def test_an_extra_keypoint_is_not_the_template() -> None:
    kp = np.vstack([FRONT, [[128, 10]]])
    edges = np.vstack([np.array(COCO_EDGES), [[0, 13]]])  # a hat on the head: head now has degree 3
    assert match_human_template(kp, edges) is None
