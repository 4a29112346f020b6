"""Body labels of a rig that has none: the chain roles for the best up, sides, torso, names.

The roles come from :func:`flexiclip.rig.part_rules.assign_roles`, tried with
the body's up along each of the four canvas directions; the canvas up gets a
head start of :data:`UPRIGHT_PRIOR` (most clipart stands upright), the other
three are tried only where they find a clear head and two legs, and the best
score wins. Then:

* a head chain of three or more keypoints gives its first keypoint to a neck;
* sides: in a front view each pair's chain lying on the character's-left side
  of the body axis is ``left``; unpaired parts well off the axis (tentacles)
  get the side they lie on; a side view leaves sides unknown;
* the torso is the keypoints of no chain, from the hips (the legs' bases; the
  hind legs' for four legs) outwards;
* ``confident`` is ``False``, with the reasons on one line, when no head, legs
  or wings were found, two chains could be the head, more than two chains look
  like arms, two or more chains have no clear role, another up explains the
  chains almost as well, a body with arms and legs has its head to one side,
  chains lie on detached pieces, or the skeleton is a single path.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from flexiclip.rig.body import Body, BodyPart, orientation_of
from flexiclip.rig.body_view import body_kind, body_up, body_view
from flexiclip.rig.chain_features import BodyFrame, ChainInfo, body_frame, chain_infos
from flexiclip.rig.limb_chains import skeleton_adjacency
from flexiclip.rig.part_rules import Roles, assign_roles

__all__ = ["TURNED_HEAD_WIDTH", "UPRIGHT_PRIOR", "infer_body", "part_names"]

#: Score head start of the canvas up over the other three directions.
UPRIGHT_PRIOR = 1.0
#: Another up than the canvas's needs a head at least this wide (of the widest half-width) and two legs.
TURNED_HEAD_WIDTH = 0.6
#: Another up within this score of the best leaves the orientation in doubt.
_ORIENTATION_MARGIN = 0.75
#: A runner-up head within this score of the head leaves the head in doubt.
_HEAD_MARGIN = 0.25
_UPS = (np.array([0.0, -1.0]), np.array([1.0, 0.0]), np.array([-1.0, 0.0]), np.array([0.0, 1.0]))
#: A human limb's joints from its tip inwards. A chain of four or more points ends in a hand or a
#: foot (the silhouette's skeleton runs to the toe), so its tip is not the wrist or the ankle.
_JOINTS = {"arm": ("wrist", "elbow", "shoulder"), "leg": ("ankle", "knee", "hip")}
_JOINTS_TO_END = {"arm": ("hand", "wrist", "elbow", "shoulder"), "leg": ("foot", "ankle", "knee", "hip")}


def _plausible(roles: Roles, infos: list[ChainInfo], frame: BodyFrame) -> bool:
    """A body not standing on the canvas bottom needs a clear head (a wide blob with a silhouette) and legs."""
    if roles.head is None or (roles.labels.count("leg") < 2 and "tentacle" not in roles.labels):
        return False
    width = infos[roles.head].peak_width
    return width is None or not frame.max_width or width >= TURNED_HEAD_WIDTH * frame.max_width


def _best_roles(infos: list[ChainInfo], frame: BodyFrame, kp: np.ndarray, active: list[int]) -> tuple[Roles, float]:
    """The best-scoring roles over the four ups (see the module docstring) and its margin over the next."""
    tried = []
    for k, u in enumerate(_UPS):
        roles = assign_roles(infos, frame, kp, u, active)
        if k == 0 or _plausible(roles, infos, frame):
            tried.append((roles.score + (UPRIGHT_PRIOR if k == 0 else 0.0), k, roles))
    tried.sort(key=lambda t: -t[0])
    margin = tried[0][0] - tried[1][0] if len(tried) > 1 else np.inf
    return tried[0][2], margin


def _main_piece(kp: np.ndarray, edges: np.ndarray, infos: list[ChainInfo]) -> tuple[list[int], set[int]]:
    """Chains and keypoints of the skeleton's largest connected piece (detached pieces get no role)."""
    adj = skeleton_adjacency(edges, kp.shape[0])
    piece = [-1] * kp.shape[0]
    for start in range(kp.shape[0]):
        if piece[start] >= 0:
            continue
        stack, piece[start] = [start], start
        while stack:
            for j in adj[stack.pop()]:
                if piece[j] < 0:
                    piece[j] = start
                    stack.append(j)
    main = Counter(piece).most_common(1)[0][0]
    return [i for i, c in enumerate(infos) if piece[c.base] == main], {k for k, p in enumerate(piece) if p == main}


def _sides(roles: Roles, infos: list[ChainInfo], kp: np.ndarray, up: np.ndarray, size: float) -> list[str | None]:
    """Front-view sides: paired chains by their across order, unpaired ones by where they lie."""
    across = np.array([-up[1], up[0]])
    centre = kp.mean(0)
    x = [float((kp[list(c.chain)].mean(0) - centre) @ across) for c in infos]
    sides: list[str | None] = [None] * len(infos)
    for a, b in roles.pairs:
        sides[a], sides[b] = ("left", "right") if x[a] >= x[b] else ("right", "left")
    for i, label in enumerate(roles.labels):
        if sides[i] is None and label in ("tentacle", "leg", "ear", "claw", "fin", "wing") and abs(x[i]) > 0.05 * size:
            sides[i] = "left" if x[i] > 0 else "right"
    return sides


def _torso(
    parts: list[BodyPart], core: list[int], kp: np.ndarray, head: BodyPart | None, up: np.ndarray,
) -> BodyPart | None:
    """The torso: core keypoints from the hips outwards (``None`` without core keypoints)."""
    if not core:
        return None
    legs = [p for p in parts if p.label == "leg"]
    hips: list[int] = sorted({b for p in legs for b in p.base if b in core})
    if len(legs) >= 4 and head is not None and len(hips) > 1:
        towards = kp[head.tip] - kp[hips].mean(0)
        far = min(float(kp[b] @ towards) for b in hips)
        hips = [b for b in hips if float(kp[b] @ towards) <= far + 1e-6]
    if not hips:
        order = sorted(core, key=lambda k: float(kp[k] @ up))
        return BodyPart("torso", None, tuple(order), ())
    origin = kp[hips].mean(0)
    chain = sorted((k for k in core if k not in hips), key=lambda k: float(np.hypot(*(kp[k] - origin))))
    return BodyPart("torso", None, tuple(chain), tuple(hips)) if chain else BodyPart("torso", None, tuple(hips), ())


def part_names(parts: list[BodyPart], num_keypoints: int, human: bool) -> list[str | None]:
    """A name for every keypoint of ``parts``: anatomical for a human's limbs, else by part.

    Parameters
    ----------
    parts : list[BodyPart]
    num_keypoints : int
        ``M``.
    human : bool
        Name arms and legs by joint (``left_wrist``, ``right_knee``) from the tip inwards.

    Returns
    -------
    list[str | None]
        ``M`` names; ``None`` for keypoints of no part.
    """
    names: list[str | None] = [None] * num_keypoints
    prefixes = [p.name.replace(" ", "_") for p in parts]
    count = Counter(prefixes)
    seen: Counter[str] = Counter()
    for p, prefix in zip(parts, prefixes):
        if count[prefix] > 1:
            seen[prefix] += 1
            prefix = f"{prefix}_{seen[prefix]}"
        joints = (_JOINTS_TO_END if len(p.chain) >= 4 else _JOINTS).get(p.label, ()) if human else ()
        for n, k in enumerate(p.chain):
            if p.label == "torso":
                continue
            from_tip = len(p.chain) - 1 - n
            side = f"{p.side}_" if p.side else ""
            if from_tip < len(joints):
                names[k] = side + joints[from_tip]
            else:
                names[k] = prefix if n == 0 else f"{prefix}_{n + 1}"
    head = next((p for p in parts if p.label == "head"), None)
    torso = next((p for p in parts if p.label == "torso"), None)
    if torso is not None:
        for n, k in enumerate(torso.chain):
            names[k] = names[k] or ("torso" if n == 0 else f"torso_{n + 1}")
        if head is not None and len(head.base) == 1 and head.base[0] in torso.chain + torso.base:
            names[head.base[0]] = "neck"
        if len(torso.base) == 1 and any(p.label == "leg" for p in parts):
            names[torso.base[0]] = "pelvis" if human else "hips"
    return names


def infer_body(keypoints: np.ndarray, edges: np.ndarray, mask: np.ndarray | None = None, scale: float = 1.0) -> Body:
    """Labels for an unlabelled rig from its skeleton and, when given, its silhouette.

    Parameters
    ----------
    keypoints, edges : np.ndarray
        ``(M, 2)`` canvas pixels and ``(E, 2)`` skeleton edges of the rig.
    mask : np.ndarray, optional
        ``(H, W)`` bool silhouette on the same canvas, ``scale`` mask pixels per
        canvas pixel; gives the chains' widths and areas.
    scale : float
        See ``mask``.

    Returns
    -------
    Body
        ``source="inferred"``.
    """
    kp = np.asarray(keypoints, dtype=np.float64)
    infos = chain_infos(kp, edges, mask, scale)
    frame = body_frame(kp, mask, scale)
    if not infos:
        torso = BodyPart("torso", None, tuple(range(kp.shape[0])), ())
        return Body(parts=(torso,), names=tuple([None] * kp.shape[0]), view="front", orientation="upright",
                    up=(0.0, -1.0), confident=False, reason="the skeleton has no limb chains to label")
    on_main, main_keypoints = _main_piece(kp, edges, infos)
    active = [i for i in on_main if not infos[i].detached]
    roles, margin = _best_roles(infos, frame, kp, active)
    if len(active) < len(infos):
        roles.notes.append(f"{len(infos) - len(active)} chains lie on detached pieces")
    parts = [BodyPart(label, None, c.chain, (c.base,)) for label, c in zip(roles.labels, infos)]
    up = body_up(parts, kp)
    view, facing = body_view(parts, kp, up)
    sides = _sides(roles, infos, kp, up, frame.size) if view == "front" else [None] * len(infos)
    parts = [BodyPart(p.label, s, p.chain, p.base) for p, s in zip(parts, sides)]
    head = next((p for p in parts if p.label == "head"), None)
    if head is not None and len(head.chain) >= 3:
        parts[parts.index(head)] = head = BodyPart("head", None, head.chain[1:], head.chain[:1])
        parts.append(BodyPart("neck", None, head.base, (infos[roles.head].base,)))  # type: ignore[index]
    in_chain = {k for p in parts for k in p.chain}
    trunk = _torso(parts, [k for k in sorted(main_keypoints) if k not in in_chain], kp, head, up)
    if trunk is not None:
        parts.append(trunk)
    order = ("head", "neck", "torso", "arm", "wing", "leg")
    parts.sort(key=lambda p: (order.index(p.label) if p.label in order else len(order), p.side != "left"))
    kind = body_kind(parts)
    names = part_names(parts, kp.shape[0], kind == "human")
    reasons = _doubts(roles, margin, infos, kind, active, view)
    return Body(parts=tuple(parts), names=tuple(names), view=view, orientation=orientation_of(up),
                up=(float(up[0]), float(up[1])), facing=facing, kind=kind, confident=not reasons,
                reason="; ".join(reasons), source="inferred")


def _doubts(
    roles: Roles, margin: float, infos: list[ChainInfo], kind: str, active: list[int], view: str,
) -> list[str]:
    """Why the labels are uncertain, one phrase each (empty when they are not)."""
    labels = [roles.labels[i] for i in active]
    out = list(roles.notes)
    if len(infos) == 2 and infos[0].base == infos[1].base and len({c.limb.base for c in infos}) == 1 \
            and not any(lb in ("leg", "head") for lb in labels):
        out.append("the skeleton is one path, so there are no limbs to tell apart")
    if roles.head is None and not any(lb in ("leg", "tentacle", "wing", "fin") for lb in labels):
        out.append("no head, legs or wings found")
    elif roles.head is None and kind not in ("bird", "fish", "octopus", "crab"):
        out.append("no head found")
    if roles.runner_up > -_HEAD_MARGIN:
        out.append("two chains could be the head")
    if labels.count("arm") > 2:
        out.append(f"{labels.count('arm')} chains look like arms")
    unknown = labels.count("limb")
    if unknown >= 2:
        out.append(f"{unknown} chains have no clear role")
    if kind == "human" and view == "side":
        out.append("a body with arms and legs whose head sits to one side")
    if margin < _ORIENTATION_MARGIN:
        out.append("another up direction fits the chains almost as well")
    return out
