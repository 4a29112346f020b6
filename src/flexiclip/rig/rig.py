"""The rig: ordered keypoints, skeleton edges and optional layers."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flexiclip.rig.body import BodyPart


@dataclass
class Layer:
    """One depth layer of a layered clipart.

    Attributes
    ----------
    name : str
        Layer name (e.g. ``"layer_0"``).
    shape_ids : list[int]
        0-based indices into ``Clipart.shapes`` (document order) of the shapes
        drawn in this layer.
    keypoint_ids : list[int]
        0-based indices into ``Rig.keypoints`` of the keypoints that drive this
        layer. A keypoint may belong to several layers (it stays shared).
    """

    name: str
    shape_ids: list[int]
    keypoint_ids: list[int]


@dataclass
class Rig:
    """Keypoints, skeleton and layers in canvas pixel coordinates.

    Attributes
    ----------
    keypoints : np.ndarray
        ``(M, 2)`` float64, keypoint positions in canvas pixels (x right, y down).
        Order is the keypoint index.
    edges : np.ndarray
        ``(E, 2)`` int64, 0-based skeleton edges between keypoints.
    layers : list[Layer]
        Empty for a single-layer clipart (every shape and keypoint in one layer).
    source : str
        Where the rig came from: ``"aniclipart"``, ``"json"`` or ``"auto"``.
    names : list[str | None] or None
        Optional name of each keypoint (``M`` entries, ``None`` where unnamed).
    parts : list[BodyPart] or None
        Optional body-part labels (:mod:`flexiclip.rig.body`); ``None`` lets
        :func:`flexiclip.rig.body_labels.body_of` infer them.
    labels_uncertain : str or None
        Why the stored labels are guesses (one line); ``None`` when they are sure.
    origin : str
        Which files gave the rig and how they were found, in the words of :func:`rig_line`
        (``"13 keypoints from a_keypoint.svg + a_skeleton.txt (AniClipart files)"``); set by
        :func:`~flexiclip.rig.resolve.resolve_rig` and the loader, ``""`` when unknown.
    """

    keypoints: np.ndarray
    edges: np.ndarray
    layers: list[Layer] = field(default_factory=list)
    source: str = "json"
    names: list[str | None] | None = None
    parts: list[BodyPart] | None = None
    labels_uncertain: str | None = None
    origin: str = ""

    @property
    def num_keypoints(self) -> int:
        return int(self.keypoints.shape[0])


def rig_line(rig: Rig) -> str:
    """The one line ``flexiclip prepare`` / ``animate`` and the web app print about the rig used:
    ``"rig: 13 keypoints from man_dance_keypoint.svg + man_dance_skeleton.txt (AniClipart files)"``,
    ``"rig: automatic (12 keypoints from the silhouette)"``, ``"rig: 9 keypoints from rig.json (--rig FILE)"``."""
    return f"rig: {rig.origin or f'{rig.num_keypoints} keypoints ({rig.source} rig)'}"
