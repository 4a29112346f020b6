"""Which keypoint is which body part, and the body's geometry per frame (:class:`BodyTrack`).

For the semantic checks of :mod:`flexiclip.metrics.motion_semantics`.

Left and right are the character's (on the image's right for a figure facing
the viewer). A rig without a part (an arm with no elbow keypoint) has ``None``
there; a rig with one pelvis keypoint names it as both hips.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from itertools import pairwise

import numpy as np

__all__ = [
    "ANICLIPART_HUMAN_ROLES",
    "BUNDLED_ROLES",
    "MAN_DANCE_ROLES",
    "PIP_ROLES",
    "ROBOT_ROLES",
    "BodyRoles",
    "BodyTrack",
    "signed_angle",
    "span",
]


@dataclass(frozen=True)
class BodyRoles:
    """Keypoint index of each body part; left/right are the character's. ``None``: the rig lacks it."""

    head: int
    left_shoulder: int
    right_shoulder: int
    left_elbow: int | None
    right_elbow: int | None
    left_wrist: int
    right_wrist: int
    left_hip: int
    right_hip: int
    left_knee: int | None
    right_knee: int | None
    left_ankle: int
    right_ankle: int

    def indices(self) -> list[int]:
        """Every index the roles name."""
        return [i for i in asdict(self).values() if i is not None]


#: AniClipart humans (UniPose's COCO order, issue 20's table).
ANICLIPART_HUMAN_ROLES = BodyRoles(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12)
#: AniClipart's ``man_dance``: 12 points, its left elbow is commented out of the keypoint file.
MAN_DANCE_ROLES = BodyRoles(0, 1, 2, None, 3, 4, 5, 6, 7, 8, 9, 10, 11)
#: Pip (``examples/pip_rig.json``, facing the viewer): 1 is the neck, 8 the pelvis (both hips).
#: The bundled ``girl`` has the same layout.
PIP_ROLES = BodyRoles(
    head=0, left_shoulder=3, right_shoulder=2, left_elbow=5, right_elbow=4, left_wrist=7, right_wrist=6,
    left_hip=8, right_hip=8, left_knee=10, right_knee=9, left_ankle=12, right_ankle=11,
)
#: The bundled ``robot``: 1 is the neck, 2 the pelvis; its left arm (6–8) bends across the body.
ROBOT_ROLES = BodyRoles(
    head=0, left_shoulder=6, right_shoulder=3, left_elbow=7, right_elbow=4, left_wrist=8, right_wrist=5,
    left_hip=2, right_hip=2, left_knee=11, right_knee=9, left_ankle=12, right_ankle=10,
)
#: Roles of the humans among the bundled cliparts, by file stem.
BUNDLED_ROLES: dict[str, BodyRoles] = {"pip": PIP_ROLES, "girl": PIP_ROLES, "robot": ROBOT_ROLES}


class BodyTrack:
    """Body geometry of keypoint trajectories, per frame.

    Parameters
    ----------
    keypoints : np.ndarray
        ``(N, M, 2)`` float64 positions per frame, pixels, y down.
    rest : np.ndarray
        ``(M, 2)`` rest pose.
    roles : BodyRoles
        Indices below ``M``.

    Attributes
    ----------
    neck, pelvis, torso : np.ndarray
        ``(N, 2)`` shoulders' midpoint, hips' midpoint and pelvis → neck vector.
    rest_pelvis : np.ndarray
        ``(2,)`` hips' midpoint at rest.
    up, across : np.ndarray
        ``(2,)`` unit rest pelvis → neck direction, and ``up`` turned by 90°.
    height : float
        Extent of the rest keypoints along ``up``, pixels.

    Raises
    ------
    ValueError
        If the rest shoulders' and hips' midpoints coincide.
    """

    def __init__(self, keypoints: np.ndarray, rest: np.ndarray, roles: BodyRoles) -> None:
        self.kp, self.rest, self.roles = keypoints, rest, roles
        self.neck = self.mid(roles.left_shoulder, roles.right_shoulder)
        self.pelvis = self.mid(roles.left_hip, roles.right_hip)
        self.torso = self.neck - self.pelvis
        self.rest_pelvis = 0.5 * (rest[roles.left_hip] + rest[roles.right_hip])
        rest_torso = 0.5 * (rest[roles.left_shoulder] + rest[roles.right_shoulder]) - self.rest_pelvis
        if np.linalg.norm(rest_torso) < 1e-9:
            raise ValueError("the rest shoulders and hips coincide: no up direction")
        self.up = rest_torso / np.linalg.norm(rest_torso)
        self.across = np.array([-self.up[1], self.up[0]])
        heights = rest @ self.up
        self.height = float(heights.max() - heights.min())

    def mid(self, a: int, b: int) -> np.ndarray:
        """``(N, 2)`` midpoint of keypoints ``a`` and ``b``."""
        return 0.5 * (self.kp[:, a] + self.kp[:, b])

    def rel_angle(self, a: int, b: int) -> np.ndarray:
        """``(N,)`` angle of bone ``a → b`` relative to the torso, degrees."""
        return signed_angle(self.kp[:, b] - self.kp[:, a], self.torso)

    def arm(self, side: str) -> tuple[int, int | None, int]:
        """``(shoulder, elbow, wrist)`` of ``"left"`` or ``"right"``."""
        r = self.roles
        return getattr(r, f"{side}_shoulder"), getattr(r, f"{side}_elbow"), getattr(r, f"{side}_wrist")

    def leg(self, side: str) -> tuple[int, int | None, int]:
        """``(hip, knee, ankle)`` of ``"left"`` or ``"right"``."""
        r = self.roles
        return getattr(r, f"{side}_hip"), getattr(r, f"{side}_knee"), getattr(r, f"{side}_ankle")

    def bone_ranges(self) -> dict[str, float]:
        """Angle range (relative to the torso) of every arm and leg bone, degrees."""
        out: dict[str, float] = {}
        for side in ("left", "right"):
            for limb, (root, mid, tip) in (("arm", self.arm(side)), ("leg", self.leg(side))):
                chain = [root, tip] if mid is None else [root, mid, tip]
                for k, (a, b) in enumerate(pairwise(chain)):
                    out[f"{side}_{limb}_{k}"] = span(self.rel_angle(a, b))
        return out

    def limb_angle(self, root: int, mid: int | None, tip: int) -> np.ndarray:
        """Angle of the first bone ``root → mid`` (``root → tip`` without ``mid``) relative to the torso."""
        return self.rel_angle(root, tip if mid is None else mid)


def signed_angle(v: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``(N,)`` signed angle from ``ref`` to ``v`` (both ``(N, 2)`` or ``ref`` ``(2,)``), degrees, unwrapped."""
    ref = np.broadcast_to(ref, v.shape)
    cross = ref[:, 0] * v[:, 1] - ref[:, 1] * v[:, 0]
    dot = np.einsum("ij,ij->i", ref, v)
    return np.degrees(np.unwrap(np.arctan2(cross, dot)))


def span(x: np.ndarray) -> float:
    """``max − min`` of ``x``."""
    return float(x.max() - x.min())
