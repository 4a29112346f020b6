"""Exact labels for rigs in the AniClipart human layout (UniPose's COCO-like order).

The template (indices as AniClipart writes them; left = the character's left)::

    0 head   1/2 left/right shoulder   3/4 elbows   5/6 wrists
    7/8 left/right hip   9/10 knees   11/12 ankles
    edges 0-1 0-2 1-2 1-3 3-5 2-4 4-6 1-7 2-8 7-8 7-9 9-11 8-10 10-12

A rig matches by **structure**, not by its count or numbering: a head of degree
two in a triangle with two shoulders, the shoulders joined to two hips that
are joined to each other, and from each shoulder one arm and from each hip one
leg, each a simple chain out to a leaf; every keypoint must be one of these.
Arms and legs of one to four keypoints are accepted, so a rig that lost an
elbow (``man_dance``: 12 points) still matches. The head is then not a
skeleton leaf; its pivot, the neck, is the midpoint of the shoulders.

Which side is left
------------------
The layout is mirror-symmetric, so the structure alone gives two namings.
When the indices follow COCO's habit of listing left before right (the
shoulder with the smaller index is joined to the hip with the smaller index),
that naming is the file's and is **kept**; the geometry then gives the view:
the file's left points on the character's left of the body axis (the viewer's
right for an upright figure) is a **front** view, on the other side a **back**
view, and shoulders and hips that nearly coincide across the axis (their mean
spread under :data:`SIDE_VIEW_SPREAD` of the torso length) a **side** view.
Without that habit the geometry names the sides of a front view.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from flexiclip.rig.body import Body, BodyPart, orientation_of
from flexiclip.rig.limb_chains import skeleton_adjacency

__all__ = ["COCO_EDGES", "COCO_NAMES", "SIDE_VIEW_SPREAD", "match_human_template"]

COCO_NAMES: tuple[str, ...] = (
    "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist",
    "left_hip", "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle",
)
COCO_EDGES: tuple[tuple[int, int], ...] = (
    (0, 1), (0, 2), (1, 2), (1, 3), (3, 5), (2, 4), (4, 6), (1, 7), (2, 8), (7, 8), (7, 9), (9, 11),
    (8, 10), (10, 12),
)
#: Shoulder and hip spread across the body axis, over the torso length, below which the view is side-on.
SIDE_VIEW_SPREAD = 0.2
_MAX_CHAIN = 4
_ARM_JOINTS = {1: ("wrist",), 2: ("elbow", "wrist"), 3: ("elbow", "wrist", "hand"),
               4: ("elbow", "forearm", "wrist", "hand")}
_LEG_JOINTS = {1: ("ankle",), 2: ("knee", "ankle"), 3: ("knee", "ankle", "foot"), 4: ("knee", "shin", "ankle", "foot")}


class _Layout(NamedTuple):
    """Keypoints of a matched layout, shoulder ``a`` side first."""

    head: int
    shoulders: tuple[int, int]
    hips: tuple[int, int]
    arms: tuple[tuple[int, ...], tuple[int, ...]]
    legs: tuple[tuple[int, ...], tuple[int, ...]]


def _chain_out(adj: list[set[int]], start: int, first: int) -> tuple[int, ...] | None:
    """Keypoints from ``first`` (a neighbour of ``start``) out to a leaf through degree-2 links."""
    chain, prev, node = [first], start, first
    while len(adj[node]) == 2:
        (node,), prev = adj[node] - {prev}, node
        if node in chain or node == start or len(chain) >= _MAX_CHAIN:
            return None
        chain.append(node)
    return tuple(chain) if len(adj[node]) == 1 else None


def _match(adj: list[set[int]], head: int, a: int, b: int) -> _Layout | None:
    """The layout with ``head`` on shoulders ``a``, ``b`` (in this order), or ``None``."""
    for ha in sorted(adj[a] - {head, b}):
        for hb in sorted(adj[b] - {head, a, ha}):
            if ha not in adj[hb]:
                continue
            arm_a, arm_b = adj[a] - {head, b, ha}, adj[b] - {head, a, hb}
            leg_a, leg_b = adj[ha] - {a, hb}, adj[hb] - {b, ha}
            if not all(len(s) == 1 for s in (arm_a, arm_b, leg_a, leg_b)):
                continue
            found = [_chain_out(adj, j, next(iter(s))) for j, s in ((a, arm_a), (b, arm_b), (ha, leg_a), (hb, leg_b))]
            chains = [c for c in found if c is not None]
            if len(chains) < 4:
                continue
            used = [head, a, b, ha, hb, *(k for c in chains for k in c)]
            if len(set(used)) != len(adj) or len(used) != len(adj):
                continue
            return _Layout(head, (a, b), (ha, hb), (chains[0], chains[1]), (chains[2], chains[3]))
    return None


def _find_layout(adj: list[set[int]]) -> _Layout | None:
    """The first head/shoulder triangle that completes the layout."""
    for head in range(len(adj)):
        if len(adj[head]) != 2:
            continue
        a, b = sorted(adj[head])
        if b not in adj[a]:
            continue
        found = _match(adj, head, a, b)
        if found is not None:
            return found
    return None


def _unit(v: np.ndarray) -> np.ndarray | None:
    n = float(np.hypot(*v))
    return v / n if n > 1e-9 else None


def match_human_template(keypoints: np.ndarray, edges: np.ndarray) -> Body | None:
    """Labels of a rig in the AniClipart human layout, or ``None`` when it is not one.

    Parameters
    ----------
    keypoints : np.ndarray
        ``(M, 2)`` canvas pixels (y down).
    edges : np.ndarray
        ``(E, 2)`` skeleton edges.

    Returns
    -------
    Body or None
        ``source="template"``, ``kind="human"``, confident; parts head (pivot:
        the shoulders' midpoint), torso (hips → shoulders), two arms and two
        legs with their sides; every keypoint named.
    """
    kp = np.asarray(keypoints, dtype=np.float64)
    adj = skeleton_adjacency(edges, kp.shape[0])
    layout = _find_layout(adj)
    if layout is None:
        return None
    (sa, sb), (ha, hb), arms, legs = layout.shoulders, layout.hips, layout.arms, layout.legs
    neck, hips = kp[[sa, sb]].mean(0), kp[[ha, hb]].mean(0)
    up = _unit(neck - hips)
    if up is None:
        return None
    across = np.array([-up[1], up[0]])  # the character's left in a front view
    torso_len = float(np.hypot(*(neck - hips)))
    spread = float(((kp[sa] - kp[sb]) + (kp[ha] - kp[hb])) @ across) / 2.0
    file_order = ha < hb  # shoulders come sorted (sa < sb): COCO lists the left shoulder and hip first
    if file_order:
        a_side, b_side = "left", "right"
        view = "front" if spread > 0 else "back"
    else:
        a_side, b_side = ("left", "right") if spread >= 0 else ("right", "left")
        view = "front"
    if abs(spread) < SIDE_VIEW_SPREAD * torso_len:
        view = "side"

    names: list[str | None] = [None] * kp.shape[0]
    names[layout.head] = "head"
    parts = [BodyPart("head", None, (layout.head,), (sa, sb))]
    left_first = a_side == "left"
    parts.append(BodyPart("torso", None, (sa, sb) if left_first else (sb, sa), (ha, hb) if left_first else (hb, ha)))
    for side, shoulder, hip, arm, leg in ((a_side, sa, ha, arms[0], legs[0]), (b_side, sb, hb, arms[1], legs[1])):
        names[shoulder], names[hip] = f"{side}_shoulder", f"{side}_hip"
        for k, joint in zip(arm, _ARM_JOINTS[len(arm)]):
            names[k] = f"{side}_{joint}"
        for k, joint in zip(leg, _LEG_JOINTS[len(leg)]):
            names[k] = f"{side}_{joint}"
        parts.append(BodyPart("arm", side, tuple(arm), (shoulder,)))
        parts.append(BodyPart("leg", side, tuple(leg), (hip,)))
    order = {"head": 0, "torso": 1, "arm": 2, "leg": 3}
    parts.sort(key=lambda p: (order[p.label], p.side != "left"))
    return Body(parts=tuple(parts), names=tuple(names), view=view, orientation=orientation_of(up),
                up=(float(up[0]), float(up[1])), kind="human", source="template")
