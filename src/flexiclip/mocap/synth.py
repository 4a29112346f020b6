"""Procedural BVH clips on a small humanoid: the bundled library's clips and test fixtures.

The skeleton stands in a T-pose, y up, facing +z, so its left is +x. Joint
names follow a family (:data:`FAMILIES`): ``mixamo`` (with an optional
``mixamorig:`` prefix), ``cmu`` (``LeftShoulder/LeftElbow/LeftWrist``, no
clavicle) or ``rokoko`` (``LeftUpperArm``, ``LeftThigh/LeftShin``). A pose is
a mapping role → ``(rx, ry, rz)`` degrees, roles ``hips, spine, neck,
{l,r}_{arm, forearm, upleg, leg}``; the root also moves by ``root`` (x, y, z).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

__all__ = ["FAMILIES", "Pose", "bvh_text"]

Pose = Mapping[str, tuple[float, float, float]]
_ROLES: dict[str, dict[str, str | None]] = {
    "mixamo": {"hips": "Hips", "spine": "Spine", "neck": "Neck", "head": "Head", "clav": "{S}Shoulder",
               "arm": "{S}Arm", "forearm": "{S}ForeArm", "hand": "{S}Hand", "upleg": "{S}UpLeg", "leg": "{S}Leg",
               "foot": "{S}Foot", "toe": "{S}ToeBase"},
    "cmu": {"hips": "Hips", "spine": "Chest", "neck": "Neck", "head": "Head", "clav": None,
            "arm": "{S}Shoulder", "forearm": "{S}Elbow", "hand": "{S}Wrist", "upleg": "{S}Hip",
            "leg": "{S}Knee", "foot": "{S}Ankle", "toe": "{S}Toe"},
    "rokoko": {"hips": "Hips", "spine": "Spine1", "neck": "Neck", "head": "Head", "clav": "{S}Shoulder",
               "arm": "{S}UpperArm", "forearm": "{S}LowerArm", "hand": "{S}Hand", "upleg": "{S}Thigh",
               "leg": "{S}Shin", "foot": "{S}Foot", "toe": "{S}Toe"},
}
FAMILIES = tuple(_ROLES)


def _joint(lines: list[str], depth: int, kind: str, name: str, offset: tuple[float, float, float],
           channels: str, children: Callable[[int], None] | None) -> None:
    pad = "  " * depth
    lines.append(f"{pad}{kind} {name}" if kind != "End" else f"{pad}End Site")
    lines.append(f"{pad}{{")
    lines.append(f"{pad}  OFFSET {offset[0]:.4f} {offset[1]:.4f} {offset[2]:.4f}")
    if kind != "End":
        lines.append(f"{pad}  CHANNELS {channels}")
    if children is not None:
        children(depth + 1)
    lines.append(f"{pad}}}")


def bvh_text(poses: list[Pose], *, family: str = "mixamo", prefix: str = "", order: str = "ZXY",
             fps: float = 30.0) -> str:
    """BVH text of the skeleton posed at each of ``poses``.

    Parameters
    ----------
    poses : list of Pose
        One per frame: role → ``(rx, ry, rz)`` degrees (missing roles: 0), and
        ``"root"`` → the hips' displacement.
    family : str
        One of :data:`FAMILIES`.
    prefix : str
        Put before every joint name (``"mixamorig:"``).
    order : str
        Rotation channel order, e.g. ``"ZXY"`` or ``"XYZ"``.
    fps : float
    """
    names = _ROLES[family]
    rot = " ".join(f"{a}rotation" for a in order)
    lines = ["HIERARCHY"]
    columns: list[tuple[str, str]] = []  # (role, channel kind) per written joint

    def name(role: str, side: str = "") -> str:
        template = names[role]
        assert template is not None
        return prefix + template.replace("{S}", side)

    def chain(depth: int, items: list[tuple[str, str, tuple[float, float, float]]]) -> None:
        role, side, off = items[0]
        columns.append((f"{side[:1].lower()}_{role}" if side else role, "rot"))
        rest = items[1:]
        rest_end = _END.get(role, (0.0, 5.0, 0.0))
        if side == "Right":
            rest_end = (-rest_end[0], rest_end[1], rest_end[2])

        def end(d: int) -> None:
            _joint(lines, d, "End", "", rest_end, "", None)
        _joint(lines, depth, "JOINT", name(role, side), off, f"3 {rot}",
               (lambda d: chain(d, rest)) if rest else end)

    def limbs(depth: int) -> None:
        for side, sx in (("Left", 1.0), ("Right", -1.0)):
            arm = [("arm", side, (sx * 15.0, 35.0, 0.0)), ("forearm", side, (sx * 25.0, 0.0, 0.0)),
                   ("hand", side, (sx * 22.0, 0.0, 0.0))]
            if names["clav"] is not None:
                arm = [("clav", side, (sx * 5.0, 35.0, 0.0)), ("arm", side, (sx * 10.0, 0.0, 0.0))] + arm[1:]
            chain(depth, arm)

    def spine(depth: int) -> None:
        chain_items = [("neck", "", (0.0, 40.0, 0.0)), ("head", "", (0.0, 10.0, 0.0))]
        columns.append(("spine", "rot"))
        def children(d: int) -> None:
            chain(d, chain_items)
            limbs(d)

        _joint(lines, depth, "JOINT", name("spine"), (0.0, 10.0, 0.0), f"3 {rot}", children)

    def root_children(depth: int) -> None:
        spine(depth)
        for side, sx in (("Left", 1.0), ("Right", -1.0)):
            chain(depth, [("upleg", side, (sx * 9.0, 0.0, 0.0)), ("leg", side, (0.0, -42.0, 0.0)),
                          ("foot", side, (0.0, -40.0, 0.0)), ("toe", side, (0.0, -5.0, 12.0))])

    columns.append(("hips", "root"))
    _joint(lines, 0, "ROOT", name("hips"), (0.0, 0.0, 0.0), f"6 Xposition Yposition Zposition {rot}",
           root_children)
    lines += ["MOTION", f"Frames: {len(poses)}", f"Frame Time: {1.0 / fps:.8f}"]
    for pose in poses:
        row: list[float] = []
        for role, kind in columns:
            if kind == "root":
                row += list(np.add((0.0, 92.0, 0.0), pose.get("root", (0.0, 0.0, 0.0))))
            angles = dict(zip("XYZ", pose.get(role, (0.0, 0.0, 0.0))))
            row += [angles[a] for a in order]
        lines.append(" ".join(f"{v:.6f}" for v in row))
    return "\n".join(lines) + "\n"


_END = {"hand": (8.0, 0.0, 0.0), "head": (0.0, 15.0, 0.0), "toe": (0.0, 0.0, 6.0)}
