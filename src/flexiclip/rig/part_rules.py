"""Rules that give each chain of an unlabelled rig a role, for one guess of the body's up.

Given ``up`` (a unit vector, canvas y down), heights are measured along it and
the across coordinate along ``(-up_y, up_x)`` (the character's left in a front
view); see :class:`flexiclip.rig.chain_pairs.UpFrame`. In this order:

1. **Legs**: chains whose tip lies in the bottom :data:`BOTTOM_BAND` of the
   keypoints' height, within :data:`GROUND` of the lowest tip, and that point
   down. A lone leg takes the chain that pairs best with it (a raised foot).
   Five or more hanging straight down, or four hanging from one place, are
   **tentacles** (five or more splayed out are a crab's legs); four whose
   bases fall in two groups far apart are the legs of a quadruped.
2. **Head**: the chain without a twin that best combines a wide end and a
   large area (with a silhouette), a high tip and a tip at an end of the
   principal axis. With a silhouette the head is found before the pairs, else
   among the chains left unpaired.
3. **Pairs** (:mod:`flexiclip.rig.chain_pairs`) of the other chains. Two or
   more pairs hanging below the centre beside legs are more legs (a crab).
4. **Ears**: short chains hanging from the head.
5. Pairs above a body on four or more legs are **antennae** when shorter than
   its legs, **claws** when much larger, else more legs. Other pairs are **wings** when
   broad for their length, raised on a body seen from the side, or on a body
   without legs, **fins** when narrow on a long legless body, else **arms**.
   Without a head, four or more alike legs and arms are **tentacles**.
6. **Tail**: in a body whose head sits to one side (seen from the side), an
   unpaired chain reaching away from the head, on the far side.
7. Everything else is a **limb** of unknown role.

:func:`assign_roles` also scores how well the guess of ``up`` explains the
chains (a head high up, legs, pairs; unknown chains cost), so the caller can
compare the four canvas directions.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flexiclip.rig.chain_features import BodyFrame, ChainInfo
from flexiclip.rig.chain_pairs import MIN_PAIR, UpFrame, best_pairs, pair_score, twins

__all__ = ["BOTTOM_BAND", "GROUND", "HEAD_WIDTH", "WING_RATIO", "Roles", "assign_roles"]

#: Fraction of the height, from the lowest keypoint up, where leg tips lie.
BOTTOM_BAND = 0.3
#: Leg tips lie within this fraction of the height of the lowest one.
GROUND = 0.12
#: A pair whose median half-width is at least this fraction of its length is broad: wings.
WING_RATIO = 0.2
#: A head's widest half-width is at least this fraction of the silhouette's widest.
HEAD_WIDTH = 0.4
#: A head tip this far across the axis (of the body size) marks a side view, where a tail may be.
SIDE_HEAD = 0.15


@dataclass
class Roles:
    """Chain roles for one guess of up (indices into the ``infos`` list).

    Attributes
    ----------
    up : np.ndarray
        ``(2,)`` the guess.
    labels : list[str]
        One label per chain.
    pairs : list[tuple[int, int]]
        Chains paired as mirror images (legs included).
    head : int or None
        The head chain.
    runner_up : float
        Head score of the second-best head candidate minus the best (``-inf`` if none).
    score : float
        How well this guess explains the chains (higher is better).
    notes : list[str]
        Doubts met on the way, one phrase each.
    """

    up: np.ndarray
    labels: list[str]
    pairs: list[tuple[int, int]] = field(default_factory=list)
    head: int | None = None
    runner_up: float = -np.inf
    score: float = 0.0
    notes: list[str] = field(default_factory=list)


def _legs(ids: list[int], infos: list[ChainInfo], f: UpFrame, kp: np.ndarray) -> tuple[list[int], str]:
    """Chains standing on the ground and what they are: ``"leg"`` or ``"tentacle"``.

    A leg's tip lies in the bottom band and within :data:`GROUND` of the height
    of the lowest tip (hands hanging low stay arms), and it points down.
    """
    size = f.size
    pool = ids
    ids = [i for i in pool if f.h(infos[i].tip_point) <= f.low + BOTTOM_BAND * f.height
           and float(infos[i].direction @ -f.up) >= 0.4 and infos[i].length >= 0.12 * f.height]
    if ids:
        ground = min(f.h(infos[i].tip_point) for i in ids)
        ids = [i for i in ids if f.h(infos[i].tip_point) <= ground + GROUND * f.height]
    if len(ids) == 1:  # a raised foot: the chain that pairs best with the standing leg
        scored = [(pair_score(infos[ids[0]], infos[j], f, kp), j) for j in pool
                  if j != ids[0] and float(infos[j].direction @ -f.up) >= 0.0 and twins(infos[ids[0]], infos[j])]
        best = max(scored, default=(0.0, -1))
        if best[0] >= MIN_PAIR + 0.3:
            ids.append(best[1])
    if len(ids) >= 5:  # tentacles hang down; a crab's or a spider's legs splay out
        down = float(np.mean([infos[i].direction @ -f.up for i in ids]))
        return ids, "tentacle" if down >= 0.8 else "leg"
    if len(ids) == 4:
        xs = np.sort([f.x(infos[i].base_point) for i in ids])
        gap = float(np.max(np.diff(xs)))
        two_groups = gap >= 0.15 * size and gap >= 2.0 * max(float(np.diff(xs)[[0, 2]].max()), 1e-9)
        return ids, "leg" if two_groups else "tentacle"
    return ids, "leg"


def head_score(wide: float, mass: float, top: float, end: float) -> float:
    """Weighted evidence for a head: relative end width and area, height of the tip, end of the axis."""
    return 0.6 * wide + 0.6 * mass + 0.6 * top + 0.3 * end


def _head(cands: list[int], infos: list[ChainInfo], f: UpFrame, frame: BodyFrame,
          kp: np.ndarray) -> tuple[int | None, float]:
    """The head among ``cands`` and the runner-up's score minus the head's (``-inf`` without one).

    A candidate needs a wide end (with a silhouette) and a tip above the centre
    or at an end of the principal axis; one with a near twin (a mirror pair of
    similar chains, like two wings) is not a head.
    """
    half_axis = max(max(abs(float((c.tip_point - frame.centre) @ frame.axis)) for c in infos), 1e-6)
    most = max((infos[i].area or 0.0 for i in cands), default=0.0)
    scores: list[tuple[float, int]] = []
    for i in cands:
        c = infos[i]
        top = f.h(c.tip_point) / (f.height / 2.0)
        end = abs(float((c.tip_point - frame.centre) @ frame.axis)) / half_axis
        wide = 0.5 if c.peak_width is None or not frame.max_width else c.peak_width / frame.max_width
        mass = 0.5 if c.area is None or most <= 0 else c.area / most
        if (c.peak_width is not None and wide < HEAD_WIDTH) or (top <= 0.0 and end < 0.6):
            continue
        twin = any(twins(c, infos[j]) and pair_score(c, infos[j], f, kp) >= 1.2
                   for j in cands if j != i)
        if not twin:
            scores.append((head_score(wide, mass, top, end), i))
    if not scores:
        return None, -np.inf
    scores.sort(reverse=True)
    return scores[0][1], (scores[1][0] - scores[0][0]) if len(scores) > 1 else -np.inf


def _pair_label(pair: tuple[int, int], infos: list[ChainInfo], f: UpFrame, frame: BodyFrame, legs: int,
                side_view: bool, leg_like: list[ChainInfo]) -> str:
    """The label of a pair (module rule 5); ``leg_like`` are the legs of a body on four or more."""
    a, b = (infos[k] for k in pair)
    if legs and leg_like and min(f.h(a.tip_point), f.h(b.tip_point)) > 0:
        if (a.length + b.length) / 2 < 0.8 * float(np.median([c.length for c in leg_like])):
            return "antenna"
        if a.area is None or b.area is None or any(c.area is None for c in leg_like):
            return "claw"
        if (a.area + b.area) / 2 >= 1.5 * float(np.median([c.area or 0.0 for c in leg_like])):
            return "claw"
        return "leg"
    broad = a.width is not None and b.width is not None and (a.width + b.width) >= WING_RATIO * (a.length + b.length)
    raised = side_view and min(f.h(a.tip_point) - f.h(a.base_point), f.h(b.tip_point) - f.h(b.base_point)) > 0
    if broad or raised:
        return "wing"
    if legs == 0:
        return "fin" if frame.elongation >= 1.8 else "wing"
    return "arm"


def assign_roles(
    infos: list[ChainInfo], frame: BodyFrame, keypoints: np.ndarray, up: np.ndarray,
    active: list[int] | None = None,
) -> Roles:
    """Label the chains assuming the body's up is ``up`` (see the module docstring).

    Parameters
    ----------
    infos : list[ChainInfo]
        The rig's chains.
    frame : BodyFrame
        Centre, principal axis and size of the figure.
    keypoints : np.ndarray
        ``(M, 2)`` canvas pixels.
    up : np.ndarray
        ``(2,)`` unit vector, canvas coordinates (y down).
    active : list[int], optional
        Chains to label (default all); the others stay ``limb`` and cost nothing.

    Returns
    -------
    Roles
    """
    kp = np.asarray(keypoints, dtype=np.float64)
    f = UpFrame(up, frame, kp)
    active = list(range(len(infos))) if active is None else list(active)
    labels = ["limb"] * len(infos)
    leg_ids, leg_label = _legs(active, infos, f, kp)
    roles = Roles(up=up, labels=labels)
    rest = [i for i in active if i not in leg_ids]
    if frame.max_width is not None:  # widths tell a head from arms: find it first
        roles.head, roles.runner_up = _head(rest, infos, f, frame, kp)
        pairs = best_pairs([i for i in rest if i != roles.head], infos, f, kp)
    else:
        pairs = best_pairs(rest, infos, f, kp)
        paired = {k for p in pairs for k in p}
        roles.head, roles.runner_up = _head([i for i in rest if i not in paired], infos, f, frame, kp)
    low = [p for p in pairs if max(f.h(infos[k].tip_point) for k in p) < 0]
    if leg_label == "leg" and leg_ids and len(low) >= 2:  # a crab's or an insect's many legs
        leg_ids += [k for p in low for k in p]
        pairs = [p for p in pairs if p not in low]
    if leg_label == "leg":
        roles.pairs += best_pairs(leg_ids, infos, f, kp)
    for i in leg_ids:
        labels[i] = leg_label
    if roles.head is not None:
        labels[roles.head] = "head"
        head = infos[roles.head]
        for i in rest:
            if i != roles.head and infos[i].base in head.chain and infos[i].length < head.length:
                labels[i] = "ear"
    legs = len(leg_ids) if leg_label == "leg" else 0
    many = [infos[i] for i in leg_ids] if legs >= 4 else []
    side_view = roles.head is not None and abs(f.x(infos[roles.head].tip_point)) > SIDE_HEAD * frame.size
    for p in pairs:
        if labels[p[0]] == "limb" and labels[p[1]] == "limb":
            labels[p[0]] = labels[p[1]] = _pair_label(p, infos, f, frame, legs, side_view, many)
            roles.pairs.append(p)
    _tentacles_without_head(roles, infos)
    if side_view:
        _tail(roles, infos, f, frame, rest)
    roles.score = _score(roles, f, infos, leg_label)
    return roles


def _tentacles_without_head(roles: Roles, infos: list[ChainInfo]) -> None:
    """Four or more alike legs and arms on a headless body are tentacles (an octopus seen whole)."""
    ids = [i for i, lb in enumerate(roles.labels) if lb in ("leg", "arm")]
    if roles.head is not None or len(ids) < 4 or "claw" in roles.labels:
        return
    lengths = np.array([infos[i].length for i in ids])
    if lengths.min() >= 0.7 * np.median(lengths) and lengths.max() <= np.median(lengths) / 0.7:
        for i in ids:
            roles.labels[i] = "tentacle"


def _tail(roles: Roles, infos: list[ChainInfo], f: UpFrame, frame: BodyFrame, rest: list[int]) -> None:
    """The unpaired chain reaching furthest away from the head, beyond the centre, is the tail."""
    away = infos[roles.head].tip_point - frame.centre  # type: ignore[index]
    away = away / max(float(np.hypot(*away)), 1e-9)
    cands = [(float((infos[i].tip_point - frame.centre) @ away), i) for i in rest
             if roles.labels[i] == "limb" and infos[i].length >= 0.1 * f.height]
    reach, i = min(cands, default=(0.0, -1))
    if i >= 0 and reach < -0.1 * frame.size:
        roles.labels[i] = "tail"


def _score(roles: Roles, f: UpFrame, infos: list[ChainInfo], leg_label: str) -> float:
    """How well the roles explain the chains: a head high up, legs, pairs; unknown chains cost."""
    labels = roles.labels
    score = 0.0
    if roles.head is not None:
        head = infos[roles.head]
        score += 2.0 + 1.5 * f.h(head.tip_point) / (f.height / 2.0)
        if head.peak_width is not None and f.max_width:
            score += 2.0 * (head.peak_width / f.max_width - 0.5)
    score += min(labels.count("leg"), 4) * 0.75 + (1.5 if leg_label == "tentacle" else 0.0)
    score += 0.75 * sum(1 for a, _ in roles.pairs if labels[a] != "leg")
    score -= 0.5 * labels.count("limb")
    return score
