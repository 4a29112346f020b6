"""The rig's body-part labels as the page shows and edits them: one ``chain -> label`` row per part.

A row is ``"4 6 8 -> left arm"``: the part's keypoints from its attachment outwards,
then its name (an optional side, ``left`` / ``right``, and one of
:data:`~flexiclip.rig.body.PART_LABELS`). The labels come from
:func:`~flexiclip.rig.body_labels.body_of` (stored in the rig, the AniClipart human
template, or inferred); edited rows are stored in the rig (:func:`label_rig`), so
they go into the run's ``rig.json`` and the motions read them (``--part`` names them).
"""

from __future__ import annotations

import re

import numpy as np

from flexiclip.errors import InputError
from flexiclip.rig.body import PART_LABELS, Body, BodyPart
from flexiclip.rig.body_labels import body_from_labels

ROW = re.compile(r"^\s*([\d\s,]+?)\s*->\s*(?:(left|right)\s+)?([a-z]+)\s*$")


def label_rows(body: Body) -> str:
    """``"chain -> name"`` lines of ``body``'s parts, in its order."""
    return "\n".join(f"{' '.join(map(str, p.chain))} -> {p.name}" for p in body.parts)


def part_names(body: Body) -> list[str]:
    """The names ``--part`` takes for ``body`` (``"left arm"``, ``"tail"``), in its order."""
    return list(dict.fromkeys(p.name for p in body.parts))


def _base(chain: tuple[int, ...], edges: np.ndarray, old: Body) -> tuple[int, ...]:
    """The attachment of ``chain``: that of the old part with the same chain, else the keypoint a
    bone joins to the chain's first one (outside the chain), else the root."""
    for p in old.parts:
        if p.chain == chain:
            return p.base
    for i, j in np.asarray(edges, dtype=np.int64).reshape(-1, 2):
        for a, b in ((i, j), (j, i)):
            if int(a) == chain[0] and int(b) not in chain:
                return (int(b),)
    return ()


def parse_label_rows(text: str, keypoints: np.ndarray, edges: np.ndarray, old: Body) -> Body:
    """The body the edited rows describe.

    Parameters
    ----------
    text : str
        ``chain -> [side] label`` rows (blank lines ignored).
    keypoints : np.ndarray
        ``(M, 2)`` the rig's keypoints.
    edges : np.ndarray
        ``(E, 2)`` its bones (for the attachment of a new chain).
    old : Body
        The labels before the edit (their attachments are kept).

    Raises
    ------
    InputError
        One line naming the row: bad syntax, an unknown label or side, a keypoint that does
        not exist.
    """
    m = int(np.asarray(keypoints).shape[0])
    parts: list[BodyPart] = []
    for n, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        match = ROW.match(line.lower())
        if match is None:
            raise InputError(f"part labels, row {n} {line.strip()!r}: write keypoints then a name, e.g. "
                             "'4 6 8 -> left arm'")
        chain = tuple(int(v) for v in re.findall(r"\d+", match.group(1)))
        side, label = match.group(2), match.group(3)
        if label not in PART_LABELS:
            raise InputError(f"part labels, row {n}: unknown label {label!r}; labels: {', '.join(PART_LABELS)}")
        bad = [i for i in chain if i >= m]
        if bad or not chain:
            raise InputError(f"part labels, row {n}: keypoint {bad[0] if bad else '(none)'} does not exist "
                             f"(the rig has {m}, 0 to {m - 1})")
        parts.append(BodyPart(label, side, chain, _base(chain, edges, old)))
    return body_from_labels(np.asarray(keypoints, dtype=np.float64), parts, list(old.names))
