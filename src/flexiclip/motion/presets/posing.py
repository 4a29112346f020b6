"""Rigid posing of labelled body parts: turns about a joint, two-bone legs, the body frame.

Every function takes a pose (``(M, 2)`` keypoints, canvas px, y down) and returns
a new one. Turning a part moves everything that hangs from it (the keypoints
beyond its attachment in the skeleton graph), so a turned arm takes its hand
along; two-bone inverse kinematics keeps a foot planted while the hips move.
Angles are in radians in screen axes: a positive angle turns from +x towards +y,
clockwise as seen on screen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexiclip.rig.body import Body, BodyPart
from flexiclip.rig.limb_chains import rotate_about, skeleton_adjacency

__all__ = ["BodyFrame", "body_frame", "downstream", "turn", "turn_to", "place_leg", "bone_elevation"]

Pose = NDArray[np.float64]


@dataclass(frozen=True)
class BodyFrame:
    """The body's own axes on the canvas, and its size.

    Attributes
    ----------
    up : np.ndarray
        ``(2,)`` unit vector, the body's up (y down canvas).
    right : np.ndarray
        ``(2,)`` unit vector 90° clockwise of ``up`` on screen: the viewer's right for
        an upright figure.
    height : float
        Extent of the rest keypoints along ``up`` (px, at least 1).
    """

    up: np.ndarray
    right: np.ndarray
    height: float


def body_frame(body: Body, rest: np.ndarray) -> BodyFrame:
    """The :class:`BodyFrame` of ``body`` on its ``(M, 2)`` rest keypoints."""
    up = np.asarray(body.up, dtype=np.float64)
    up = up / (np.linalg.norm(up) or 1.0)
    right = np.array([-up[1], up[0]])  # (0, -1) -> (1, 0)
    along = rest @ up
    return BodyFrame(up, right, max(float(along.max() - along.min()), 1.0))


def downstream(edges: np.ndarray, num_keypoints: int, joint: int | tuple[int, ...], first: int) -> list[int]:
    """Keypoints that move when the skeleton turns at ``joint`` towards ``first``.

    The connected component of ``first`` once the ``joint`` keypoints are taken out of
    the skeleton graph; if that holds more than half the keypoints (the graph joins
    up again past the joint, so it is the body rather than a branch), only ``first``.

    Parameters
    ----------
    edges, num_keypoints
        The skeleton, as for :func:`~flexiclip.rig.limb_chains.limb_chains`.
    joint : int or tuple of int
        The pivot keypoint(s), which stay put.
    first : int
        The keypoint next to the joint on the moving side.
    """
    stop = {joint} if isinstance(joint, int) else set(joint)
    adj = skeleton_adjacency(edges, num_keypoints)
    seen, todo = {first}, [first]
    while todo:
        v = todo.pop()
        for w in adj[v]:
            if w not in seen and w not in stop:
                seen.add(w)
                todo.append(w)
    if 2 * len(seen) > num_keypoints:  # not a branch: the graph joins up again past the joint
        return [first]
    return sorted(seen)


def turn(pose: Pose, body: Body, edges: np.ndarray, part: BodyPart, angle: float, start: int = 0) -> Pose:
    """Turn ``part`` rigidly by ``angle`` about its attachment (``start = 0``) or about
    chain keypoint ``start − 1`` (an elbow, a knee), with everything hanging from it.

    Parameters
    ----------
    pose : np.ndarray
        ``(M, 2)``.
    body : Body
    edges : np.ndarray
        ``(E, 2)`` skeleton edges.
    part : BodyPart
    angle : float
        Radians, screen axes (positive = clockwise on screen).
    start : int
        Chain position of the first keypoint that moves.
    """
    if start >= len(part.chain) or angle == 0.0:
        return np.array(pose, dtype=np.float64)
    pivot = part.pivot(pose) if start == 0 else pose[part.chain[start - 1]]
    if pivot is None:
        return np.array(pose, dtype=np.float64)
    joint: int | tuple[int, ...] = part.base if start == 0 else part.chain[start - 1]  # (a root returned above)
    moving = downstream(edges, len(pose), joint, part.chain[start])
    out = np.array(pose, dtype=np.float64)  # a new float64 pose: integer keypoints are not rounded
    out[moving] = rotate_about(out[moving], pivot, angle)
    return out


def bone_elevation(pose: Pose, frame: BodyFrame, a: np.ndarray, b: np.ndarray, outward: float) -> float:
    """Elevation (radians) of the bone ``a → b`` above the body's horizontal, on the side
    ``outward`` (+1 = the viewer's right of an upright body, −1 = left): 0 = straight out,
    +π/2 = straight up, −π/2 = hanging down."""
    d = np.asarray(b, dtype=np.float64) - np.asarray(a, dtype=np.float64)
    return math.atan2(float(d @ frame.up), float(d @ frame.right) * outward)


def turn_to(pose: Pose, body: Body, edges: np.ndarray, frame: BodyFrame, part: BodyPart, start: int,
            elevation: float, outward: float) -> Pose:
    """Turn ``part`` at chain position ``start`` so that its next bone points at ``elevation``
    (radians above the body's horizontal, on side ``outward``), the short way round."""
    if start >= len(part.chain):
        return np.array(pose, dtype=np.float64)
    a = part.pivot(pose) if start == 0 else pose[part.chain[start - 1]]
    if a is None:
        return np.array(pose, dtype=np.float64)
    now = bone_elevation(pose, frame, a, pose[part.chain[start]], outward)
    # elevation grows towards ``up``; on screen that is anticlockwise on the right side
    delta = (elevation - now + math.pi) % (2 * math.pi) - math.pi
    return turn(pose, body, edges, part, -delta * outward, start)


def place_leg(pose: Pose, rest: Pose, leg: BodyPart, hip: np.ndarray, foot: np.ndarray, bend: np.ndarray,
              foreshorten: bool = False) -> Pose:
    """Put the leg's ankle on ``foot`` with the leg hanging from ``hip``.

    The first two chain keypoints are the knee and the ankle (a one-keypoint leg only
    moves its tip to ``foot``); keypoints beyond the ankle (a foot, toes) keep their
    rest offset from it. A foot less than 1e-9 px from the hip leaves the pose as it is.

    * Seen from the side (``foreshorten=False``): two-bone inverse kinematics, the knee
      on the side of ``bend`` (a ``(2,)`` direction; one along the hip → foot line ``d``
      puts it on the side of ``(−d_y, d_x)``); out of reach (from 1e-9 px short of it) the
      leg stretches straight towards the foot; a foot nearer the hip than the bones' length
      difference folds the leg to that reach. Bone lengths are kept. A leg without a base
      hangs from its knee (a thigh of length 0).
    * Seen from the front or back (``foreshorten=True``) a knee bends towards the
      viewer: the rest leg is turned onto the hip → foot line and shortened along it
      (the knee keeps its rest offset across the line), as a leg foreshortens; a rest
      leg of no length counts as 1 px long.

    Parameters
    ----------
    pose, rest : np.ndarray
        ``(M, 2)`` the pose to change and the rest pose (for the bone lengths).
    leg : BodyPart
    hip, foot, bend : np.ndarray
        ``(2,)`` each.
    foreshorten : bool
    """
    out = np.array(pose, dtype=np.float64)  # a new float64 pose: integer keypoints are not rounded
    chain = leg.chain
    if len(chain) == 1:
        out[chain[0]] = foot
        return out
    knee, ankle = chain[0], chain[1]
    base = rest[list(leg.base)].mean(axis=0) if leg.base else rest[knee]
    l1 = float(np.linalg.norm(rest[knee] - base))
    l2 = float(np.linalg.norm(rest[ankle] - rest[knee]))
    d = np.asarray(foot, dtype=np.float64) - hip
    dist = float(np.linalg.norm(d))
    if dist < 1e-9:
        return out
    axis = d / dist
    normal = np.array([-axis[1], axis[0]])
    if foreshorten:
        rest_d = rest[ankle] - base
        rest_dist = float(np.linalg.norm(rest_d)) or 1.0
        rest_axis = rest_d / rest_dist
        rel = rest[knee] - base
        reach = min(dist, rest_dist)  # out of reach, the foot stays a little short of its mark
        along = float(rel @ rest_axis) * reach / rest_dist
        across = float(rel @ np.array([-rest_axis[1], rest_axis[0]]))
        new_knee, new_ankle = hip + axis * along + normal * across, hip + axis * reach
    elif dist >= l1 + l2 - 1e-9:
        new_knee, new_ankle = hip + axis * l1, hip + axis * (l1 + l2)
    else:
        dist = max(dist, abs(l1 - l2) + 1e-6)
        along = (l1**2 - l2**2 + dist**2) / (2 * dist)
        h = math.sqrt(max(l1**2 - along**2, 0.0))
        if float(normal @ bend) < 0:
            normal = -normal
        new_knee, new_ankle = hip + axis * along + normal * h, hip + axis * dist
    offset = new_ankle - rest[ankle]
    out[knee], out[ankle] = new_knee, new_ankle
    for k in chain[2:]:
        out[k] = rest[k] + offset
    return out
