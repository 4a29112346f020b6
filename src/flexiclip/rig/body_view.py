"""What labelled parts say about the whole body: its up, view, facing and kind.

Used for labels of every origin (stored in ``rig.json``, from the AniClipart
template, inferred), so a user who fixes a label in ``rig.json`` sees the view
and orientation follow.

Rules
-----
* **up** (unit, canvas y down), first that applies: hips → shoulders (mean arm
  pivot minus mean leg pivot, when they are at least :data:`MIN_TORSO` of the
  body apart); away from the legs (minus the mean unit direction pivot → tip
  of the legs, else of the tentacles); the torso from its base to its
  chain; else the canvas up.
* **view**: parts labelled left and right of the same kind (arms, legs, wings…)
  give the spread of the left ones over the right ones across the body axis
  (of their pivots, or of their chains where the pivots coincide):
  positive, the character's left on the character's-left side of the axis, is a
  **front** view, negative a **back** view, under :data:`SIDE_SPREAD` of the
  body size a **side** view. Without sided pairs: a head well off the axis
  (legs below, head to one end, like a dog) is a side view, else front.
* **facing** (side views): where the head lies across the axis, in screen
  terms for an upright body: ``"right"`` or ``"left"``.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from flexiclip.rig.body import BodyPart

__all__ = ["MIN_TORSO", "SIDE_SPREAD", "body_kind", "body_up", "body_view"]

#: Shoulders and hips closer than this fraction of the body size give no up direction.
MIN_TORSO = 0.05
#: Left/right spread under this fraction of the body size: a side view.
SIDE_SPREAD = 0.035
#: A head tip further across the axis than this fraction of the body size: seen from the side.
SIDE_HEAD_OFFSET = 0.2


def _unit(v: np.ndarray) -> np.ndarray | None:
    n = float(np.hypot(*v))
    return v / n if n > 1e-9 else None


def _anchor(p: BodyPart, kp: np.ndarray) -> np.ndarray:
    """The part's pivot, or its first keypoint for a part hanging from the root."""
    pivot = p.pivot(kp)
    return pivot if pivot is not None else kp[p.chain[0]]


def _size(kp: np.ndarray) -> float:
    return float(np.hypot(*(kp.max(0) - kp.min(0)))) or 1.0


def _spread(left: list[BodyPart], right: list[BodyPart], kp: np.ndarray, across: np.ndarray) -> float:
    """Left minus right across the axis: of the pivots, or of the chains when the pivots coincide."""
    pivots = float((np.mean([_anchor(p, kp) for p in left], 0) - np.mean([_anchor(p, kp) for p in right], 0)) @ across)
    if abs(pivots) > 1e-6:
        return pivots
    chains = [np.mean([kp[list(p.chain)].mean(0) for p in ps], 0) for ps in (left, right)]
    return float((chains[0] - chains[1]) @ across)


def body_up(parts: list[BodyPart], keypoints: np.ndarray, fallback: np.ndarray | None = None) -> np.ndarray:
    """The body's up from its parts (module rules).

    Parameters
    ----------
    parts : list[BodyPart]
    keypoints : np.ndarray
        ``(M, 2)`` canvas pixels.
    fallback : np.ndarray, optional
        ``(2,)`` used when no rule applies (default the canvas up ``(0, -1)``).

    Returns
    -------
    np.ndarray
        ``(2,)`` unit vector.
    """
    kp = np.asarray(keypoints, dtype=np.float64)
    arms = [p for p in parts if p.label == "arm"]
    legs = [p for p in parts if p.label == "leg"]
    if arms and legs:
        v = np.mean([_anchor(p, kp) for p in arms], 0) - np.mean([_anchor(p, kp) for p in legs], 0)
        if float(np.hypot(*v)) >= MIN_TORSO * _size(kp):
            return _unit(v)  # type: ignore[return-value]
    ground = legs or [p for p in parts if p.label == "tentacle"]
    dirs = [u for p in ground if (u := _unit(kp[p.tip] - _anchor(p, kp))) is not None]
    v = _unit(-np.mean(dirs, 0)) if dirs else None
    if v is not None:
        return v
    torso = next((p for p in parts if p.label == "torso" and p.base), None)
    if torso is not None:
        v = _unit(kp[list(torso.chain)].mean(0) - _anchor(torso, kp))
        if v is not None:
            return v
    return np.array([0.0, -1.0]) if fallback is None else np.asarray(fallback, dtype=np.float64)


def body_view(parts: list[BodyPart], keypoints: np.ndarray, up: np.ndarray) -> tuple[str, str | None]:
    """``(view, facing)`` of a body whose up is ``up`` (module rules)."""
    kp = np.asarray(keypoints, dtype=np.float64)
    across = np.array([-up[1], up[0]])
    size = _size(kp)
    spreads = []
    for label in sorted({p.label for p in parts if p.side}):
        left = [p for p in parts if p.label == label and p.side == "left"]
        right = [p for p in parts if p.label == label and p.side == "right"]
        if left and right:
            spreads.append(_spread(left, right, kp, across))
    head = next((p for p in parts if p.label == "head"), None)
    offset = float((kp[head.tip] - kp.mean(0)) @ across) if head is not None else 0.0
    facing = "right" if offset > 0 else "left"
    if spreads:
        spread = float(np.mean(spreads))
        if abs(spread) < SIDE_SPREAD * size:
            return "side", facing if head is not None else None
        return ("front" if spread > 0 else "back"), None
    if head is not None and abs(offset) > SIDE_HEAD_OFFSET * size:
        return "side", facing
    return "front", None


def body_kind(parts: list[BodyPart]) -> str:
    """``human``, ``quadruped``, ``crab``, ``bird``, ``octopus``, ``fish``, ``creature`` or ``unknown``."""
    n = Counter(p.label for p in parts)
    if n["claw"] >= 2:
        return "crab"
    if n["leg"] >= 4:
        return "quadruped"
    if n["arm"] == 2 and n["leg"] == 2:
        return "human"
    if n["wing"] >= 2:
        return "bird"
    if n["tentacle"] >= 3:
        return "octopus"
    if n["fin"] or (n["tail"] and not n["leg"]):
        return "fish"
    if n["head"] or n["leg"] or n["arm"]:
        return "creature"
    return "unknown"
