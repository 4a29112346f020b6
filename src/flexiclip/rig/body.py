"""What a rig's keypoints are: body parts, their sides, the view and the body's up.

A :class:`BodyPart` is a labelled chain of keypoints hanging from an
attachment (its *base*); a :class:`Body` gathers the parts of one rig with the
view (``front``, ``side``, ``back``), the orientation (``upright``, ``lying``,
``inverted``) and the body's up direction derived from them.

Conventions
-----------
* Canvas coordinates: x right, y down; ``up`` is a unit vector in them, so an
  upright figure has ``up == (0, -1)``.
* ``side`` is the **character's** side: in a front view the character's left
  lies on the viewer's right (larger x for an upright figure), in a back view
  on the viewer's left. Unpaired parts and the parts of a side view whose
  depth is unknown have ``side=None``.
* ``base`` is a tuple of keypoint indices; the attachment point (the pivot a
  part turns about) is their mean. One index is an ordinary joint; two are a
  virtual pivot, e.g. the neck of an AniClipart human, midway between the
  shoulders; ``()`` is the body's root (the torso of a rig with one junction).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "ORIENTATIONS",
    "PART_LABELS",
    "SIDES",
    "VIEWS",
    "Body",
    "BodyPart",
    "orientation_of",
    "pivot_of",
]

#: Part labels a rig may carry (``limb`` is a chain whose role is unknown).
PART_LABELS: tuple[str, ...] = (
    "head", "neck", "torso", "arm", "leg", "wing", "tail", "fin", "ear", "tentacle", "claw",
    "antenna", "limb",
)
SIDES: tuple[str | None, ...] = ("left", "right", None)
VIEWS: tuple[str, ...] = ("front", "side", "back")
ORIENTATIONS: tuple[str, ...] = ("upright", "lying", "inverted")
#: An up direction within this angle of the canvas up (or down) is upright (inverted).
UPRIGHT_DEGREES = 45.0


def pivot_of(indices: tuple[int, ...], keypoints: np.ndarray) -> np.ndarray | None:
    """Mean of ``keypoints[indices]``, the attachment point of a base.

    Parameters
    ----------
    indices : tuple[int, ...]
        Keypoint indices; ``()`` has no point.
    keypoints : np.ndarray
        ``(M, 2)`` canvas pixels.

    Returns
    -------
    np.ndarray or None
        ``(2,)`` float64, or ``None`` for an empty base.
    """
    if not indices:
        return None
    mean: np.ndarray = np.asarray(keypoints, dtype=np.float64)[list(indices)].mean(axis=0)
    return mean


def orientation_of(up: np.ndarray | tuple[float, float]) -> str:
    """``"upright"``, ``"lying"`` or ``"inverted"`` for a unit ``(2,)`` up vector (y down)."""
    cos = float(-np.asarray(up, dtype=np.float64)[1])
    limit = math.cos(math.radians(UPRIGHT_DEGREES))
    if cos >= limit:
        return "upright"
    if cos <= -limit:
        return "inverted"
    return "lying"


@dataclass(frozen=True)
class BodyPart:
    """One labelled part of a body.

    Attributes
    ----------
    label : str
        One of :data:`PART_LABELS`.
    side : str or None
        ``"left"`` / ``"right"`` (the character's), or ``None``.
    chain : tuple[int, ...]
        The keypoints of the part from its attachment outwards (``chain[-1]``
        is the tip); for the torso, its keypoints from the hips up.
    base : tuple[int, ...]
        Keypoints whose mean is the attachment point the part turns about
        (see the module docstring); ``()`` for the root.
    """

    label: str
    side: str | None
    chain: tuple[int, ...]
    base: tuple[int, ...] = ()

    @property
    def name(self) -> str:
        """Readable name: ``"left arm"``, ``"head"``."""
        return f"{self.side} {self.label}" if self.side else self.label

    @property
    def tip(self) -> int:
        """The outermost keypoint."""
        return self.chain[-1]

    def pivot(self, keypoints: np.ndarray) -> np.ndarray | None:
        """``(2,)`` attachment point on ``(M, 2)`` keypoints (``None`` for the root)."""
        return pivot_of(self.base, keypoints)


@dataclass(frozen=True)
class Body:
    """The labelled body of a rig.

    Attributes
    ----------
    parts : tuple[BodyPart, ...]
        Labelled parts; keypoints of no part move with the torso.
    names : tuple[str | None, ...]
        One name per keypoint (``"left_elbow"``, ``"head"``), ``None`` where unnamed.
    view : str
        ``"front"``, ``"side"`` or ``"back"``.
    orientation : str
        ``"upright"``, ``"lying"`` or ``"inverted"`` (from ``up``).
    up : tuple[float, float]
        The body's up as a unit vector in canvas coordinates (y down): hips →
        shoulders when both are known, else away from the legs, else the
        principal axis towards the head.
    facing : str or None
        In a side view, the way the head points on screen: ``"left"`` or ``"right"``.
    kind : str
        ``"human"``, ``"quadruped"``, ``"bird"``, ``"fish"``, ``"octopus"``,
        ``"creature"`` or ``"unknown"``.
    confident : bool
        ``False`` when the labels are guesses the motions should not rely on.
    reason : str
        One line saying why the labels are uncertain; ``""`` when confident.
    source : str
        ``"rig"`` (labels stored in the rig), ``"template"`` (the AniClipart
        human layout) or ``"inferred"`` (skeleton and silhouette).
    """

    parts: tuple[BodyPart, ...]
    names: tuple[str | None, ...]
    view: str
    orientation: str
    up: tuple[float, float]
    facing: str | None = None
    kind: str = "unknown"
    confident: bool = True
    reason: str = ""
    source: str = "inferred"

    def find(self, label: str, side: str | None = None) -> list[BodyPart]:
        """Every part with ``label`` (and ``side`` when given), in rig order."""
        return [p for p in self.parts if p.label == label and (side is None or p.side == side)]

    def part(self, label: str, side: str | None = None) -> BodyPart | None:
        """The first part with ``label`` (and ``side``), or ``None``."""
        found = self.find(label, side)
        return found[0] if found else None

    @property
    def neck(self) -> tuple[int, ...] | None:
        """Keypoints whose mean is the neck (the head's pivot), or ``None`` without a head."""
        head = self.part("head")
        return head.base if head is not None and head.base else None

    @property
    def hips(self) -> tuple[int, ...] | None:
        """Keypoints whose mean is the hips (the torso's base), or ``None``."""
        torso = self.part("torso")
        return torso.base if torso is not None and torso.base else None

    def summary_lines(self) -> list[str]:
        """Short lines for a terminal: view and orientation, one per part, the doubt if any."""
        lines = [f"body: {self.kind}, {self.view} view, {self.orientation} (labels: {self.source})"]
        for p in self.parts:
            lines.append(f"  {p.name}: keypoints {' '.join(map(str, p.chain))}"
                         + (f" from {'+'.join(map(str, p.base))}" if p.base else ""))
        if not self.confident:
            lines.append(f"  labels uncertain: {self.reason}")
        return lines
