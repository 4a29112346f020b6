"""Body labels in ``rig.json``: optional ``names``, ``parts`` and ``labels_uncertain``.

::

    "names": ["head", "left_shoulder", null, ...],          one per keypoint, null allowed
    "parts": [{"label": "arm", "side": "left", "chain": [3, 5], "base": [1]}, ...],
    "labels_uncertain": "no head found"                      only when the labels are guesses

``label`` is one of :data:`flexiclip.rig.body.PART_LABELS`; ``side`` is
``"left"``, ``"right"`` (the character's) or ``null``; ``chain`` lists the
part's keypoints from its attachment outwards; ``base`` (optional) the
keypoints whose mean is the attachment point; without it, the one skeleton
neighbour of ``chain[0]`` outside the chain (none: the part hangs from the
root). The keys are written only when a rig has labels, and files without
them read as before.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flexiclip.errors import RigError
from flexiclip.rig.body import PART_LABELS, BodyPart
from flexiclip.rig.limb_chains import skeleton_adjacency
from flexiclip.rig.rig import Rig

__all__ = ["labels_from_dict", "labels_to_dict"]


def labels_to_dict(rig: Rig) -> dict[str, Any]:
    """The label keys of ``rig`` for ``rig.json`` (empty when it has no labels)."""
    out: dict[str, Any] = {}
    if rig.names is not None:
        out["names"] = [None if n is None else str(n) for n in rig.names]
    if rig.parts is not None:
        out["parts"] = [{"label": p.label, "side": p.side, "chain": [int(k) for k in p.chain],
                         "base": [int(k) for k in p.base]} for p in rig.parts]
    if rig.labels_uncertain:
        out["labels_uncertain"] = str(rig.labels_uncertain)
    return out


def _indices(value: object, m: int, where: str, name: str, empty: bool) -> tuple[int, ...]:
    if not isinstance(value, list) or (not value and not empty) or not all(
            isinstance(k, int) and not isinstance(k, bool) for k in value):
        raise RigError(f"{name}: {where} must be a list of 0-based keypoint indices")
    bad = [k for k in value if not 0 <= k < m]
    if bad:
        raise RigError(f"{name}: {where} index {bad[0]} is out of range ({m} keypoints)")
    if len(set(value)) != len(value):
        raise RigError(f"{name}: {where} repeats a keypoint")
    return tuple(value)


def _base(chain: tuple[int, ...], adj: list[set[int]]) -> tuple[int, ...]:
    """The attachment of a part given without ``base``: chain[0]'s one neighbour outside the chain."""
    outside = sorted(adj[chain[0]] - set(chain))
    return (outside[0],) if len(outside) == 1 else ()


def _part(entry: object, n: int, m: int, adj: list[set[int]], name: str) -> BodyPart:
    if not isinstance(entry, dict):
        raise RigError(f"{name}: part {n} must be an object with label, side, chain")
    label = entry.get("label")
    if label not in PART_LABELS:
        raise RigError(f"{name}: part {n} label {label!r} is not one of {', '.join(PART_LABELS)}")
    side = entry.get("side")
    if side not in ("left", "right", None):
        raise RigError(f"{name}: part {n} side must be \"left\", \"right\" or null, not {side!r}")
    chain = _indices(entry.get("chain"), m, f"part {n} 'chain'", name, empty=False)
    if "base" in entry:
        base = _indices(entry["base"], m, f"part {n} 'base'", name, empty=True)
    else:
        base = _base(chain, adj)
    return BodyPart(str(label), side, chain, base)


def labels_from_dict(
    data: dict[str, Any], num_keypoints: int, edges: np.ndarray, name: str = "rig.json",
) -> tuple[list[str | None] | None, list[BodyPart] | None, str | None]:
    """``(names, parts, labels_uncertain)`` from a parsed ``rig.json`` (each ``None`` when absent).

    Parameters
    ----------
    data : dict
        The parsed file.
    num_keypoints : int
        ``M``; names must number ``M``, indices lie in ``[0, M)``.
    edges : np.ndarray
        ``(E, 2)`` skeleton edges, for parts given without ``base``.
    name : str
        File name for the messages.

    Raises
    ------
    RigError
        One line naming the file, for a malformed key.
    """
    names_raw = data.get("names")
    names: list[str | None] | None = None
    if names_raw is not None:
        if not isinstance(names_raw, list) or not all(v is None or isinstance(v, str) for v in names_raw):
            raise RigError(f"{name}: 'names' must be a list of strings or null, one per keypoint")
        if len(names_raw) != num_keypoints:
            raise RigError(f"{name}: 'names' has {len(names_raw)} entries for {num_keypoints} keypoints")
        names = list(names_raw)
    parts_raw = data.get("parts")
    parts: list[BodyPart] | None = None
    if parts_raw is not None:
        if not isinstance(parts_raw, list):
            raise RigError(f"{name}: 'parts' must be a list of {{label, side, chain}} objects")
        adj = skeleton_adjacency(edges, num_keypoints)
        parts = [_part(entry, n, num_keypoints, adj, name) for n, entry in enumerate(parts_raw)]
    note = data.get("labels_uncertain")
    if note is not None and not isinstance(note, str):
        raise RigError(f"{name}: 'labels_uncertain' must be a string")
    return names, parts, (" ".join(note.split()) or None) if isinstance(note, str) else None
