"""BVH parsing and forward kinematics against hand-computed positions; malformed files."""

from __future__ import annotations

import numpy as np
import pytest

from flexiclip.errors import InputError
from flexiclip.mocap.bvh import MAX_FRAMES, parse_bvh

HEAD = """HIERARCHY
ROOT {p}Hips
{{
  OFFSET 1 2 3
  CHANNELS 6 Xposition Yposition Zposition {order}
  JOINT {p}LeftArm
  {{
    OFFSET 0 1 0
    CHANNELS 3 {order}
    End Site
    {{
      OFFSET 2 0 0
    }}
  }}
}}
MOTION
Frames: {frames}
Frame Time: 0.04
"""


def bvh(order: str, rows: list[str], prefix: str = "", frames: int | None = None) -> str:
    chans = " ".join(f"{a}rotation" for a in order)
    return HEAD.format(p=prefix, order=chans, frames=len(rows) if frames is None else frames) + "\n".join(rows) + "\n"


def test_offsets_and_root_translation_add_up_at_rest():
    clip = parse_bvh(bvh("ZXY", ["10 0 0 0 0 0 0 0 0"]))
    pos = clip.positions()[0]
    assert clip.names == ("Hips", "LeftArm", "LeftArm_end") and clip.parents == (-1, 0, 1)
    np.testing.assert_allclose(pos, [[11, 2, 3], [11, 3, 3], [13, 3, 3]])
    assert clip.frame_time == pytest.approx(0.04)


@pytest.mark.parametrize("order", ["ZXY", "XYZ", "YZX"])
def test_parent_rotations_carry_children_in_any_channel_order(order):
    # the root turns 90 deg about x (y -> z), the arm 90 deg about z; hand-computed below
    values = {"X": 90.0, "Y": 0.0, "Z": 0.0}
    arm = {"X": 0.0, "Y": 0.0, "Z": 90.0}
    row = "0 0 0 " + " ".join(str(values[a]) for a in order) + " " + " ".join(str(arm[a]) for a in order)
    pos = parse_bvh(bvh(order, [row])).positions()[0]
    # root at (1,2,3); arm offset (0,1,0) turned by Rx(90) -> (0,0,1): arm at (1,2,4)
    np.testing.assert_allclose(pos[1], [1, 2, 4], atol=1e-12)
    # end offset (2,0,0): arm's Rz(90) -> (0,2,0), then root's Rx(90) -> (0,0,2): end at (1,2,6)
    np.testing.assert_allclose(pos[2], [1, 2, 6], atol=1e-12)


def test_zxy_and_xyz_orders_differ_as_computed_by_hand():
    # one joint with rx = 90 and rz = 90 applied to its End Site offset (2, 0, 0)
    def end(order: str) -> np.ndarray:
        angles = {"X": 90.0, "Y": 0.0, "Z": 90.0}
        row = "0 0 0 0 0 0 " + " ".join(str(angles[a]) for a in order)
        return parse_bvh(bvh(order, [row])).positions()[0, 2] - np.array([1, 3, 3])

    # ZXY: Rz(90) @ Rx(90) @ (2,0,0) = Rz(90) @ (2,0,0) = (0,2,0)
    np.testing.assert_allclose(end("ZXY"), [0, 2, 0], atol=1e-12)
    # XYZ: Rx(90) @ Rz(90) @ (2,0,0) = Rx(90) @ (0,2,0) = (0,0,2)
    np.testing.assert_allclose(end("XYZ"), [0, 0, 2], atol=1e-12)


def test_a_rotation_about_y_turns_x_towards_minus_z():
    row = "0 0 0 0 0 0 " + " ".join({"Z": "0", "X": "0", "Y": "90"}[a] for a in "ZXY")
    end = parse_bvh(bvh("ZXY", [row])).positions()[0, 2] - np.array([1, 3, 3])
    np.testing.assert_allclose(end, [0, 0, -2], atol=1e-12)


def test_name_prefixes_are_kept_in_the_names():
    clip = parse_bvh(bvh("ZXY", ["0 0 0 0 0 0 0 0 0"], prefix="mixamorig:"))
    assert clip.names[:2] == ("mixamorig:Hips", "mixamorig:LeftArm")


@pytest.mark.parametrize("text, message", [
    (bvh("ZXY", ["0 0 0 0 0 0 0 0 0"]).split("End Site")[0], "truncated"),
    (bvh("ZXY", ["0 0 0 0 0 0 0 0 0"]).split("Frames")[0], "truncated"),
    (bvh("ZXY", ["0 0 0 0 0 0 0 0 0"], frames=3), "truncated: 3 frames declared, 1 found"),
    (bvh("ZXY", ["0 0 0 0 0 nan 0 0 0"]), "not finite"),
    (bvh("ZXY", ["0 0 0 0 0 inf 0 0 0"]), "not finite"),
    (bvh("ZXY", [], frames=0), "no frames"),
    (bvh("ZXY", ["0 0 0 0 0 0 0 0"]), "8 values, the channels need 9"),
    (bvh("ZXY", ["0 0 0 0 0 0 0 0 0 0"]), "10 values"),
    (bvh("ZXY", ["0 0 0 0 0 x 0 0 0"]), "not a number"),
    ("ROOT Hips\n", "no HIERARCHY"),
    (bvh("ZXY", ["0 0 0 0 0 0 0 0 0"]).replace("CHANNELS 3", "CHANNELS 4"), "CHANNELS"),
    (bvh("ZXY", ["0 0 0 0 0 0 0 0 0"]).replace("Zrotation", "Wrotation"), "unknown channel"),
])
def test_malformed_files_raise_one_line(text, message):
    with pytest.raises(InputError, match=message) as err:
        parse_bvh(text, "clip.bvh")
    assert "\n" not in str(err.value)


def test_a_million_frames_are_refused_before_the_motion_is_read():
    # one row for a million declared: refused by the cap (not by the row count, read later)
    text = bvh("ZXY", ["0 0 0 0 0 0 0 0 0"], frames=1_000_000)
    with pytest.raises(InputError, match=f"at most {MAX_FRAMES}"):
        parse_bvh(text)


def test_a_byte_order_mark_and_crlf_line_ends_are_read(tmp_path):
    from flexiclip.mocap.bvh import read_bvh

    path = tmp_path / "bom.bvh"
    path.write_bytes(b"\xef\xbb\xbf" + bvh("ZXY", ["10 0 0 0 0 0 0 0 0"]).replace("\n", "\r\n").encode())
    np.testing.assert_allclose(read_bvh(path).positions()[0, 0], [11, 2, 3])
