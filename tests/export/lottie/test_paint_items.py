"""paint: the Lottie items' fields, keyframes and fall-backs, as documented."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from flexiclip.export.lottie.paint import (LINEAR_IN, LINEAR_OUT, drawable_gradient, fill_item, gradient_frames,
                                           gradient_of, group_transform, is_drawn, keyframed, num, rounded,
                                           static, static_transform, stroke_item)
from flexiclip.svg.paint import Gradient, GradientPaint, GradientStop, ShapePaint

TWO = (GradientStop(0.0, (1.0, 0.5, 0.0), 1.0), GradientStop(1.0, (0.0, 0.25, 1.0), 1.0))
LINEAR = {"x1": 0.0, "y1": 0.0, "x2": 10.0, "y2": 0.0}
RADIAL = {"cx": 0.0, "cy": 0.0, "r": 5.0, "fx": 2.0, "fy": 0.0, "fr": 0.0}


def _paint(kind: str = "linear", stops: tuple = TWO, geometry: dict | None = None, opacity: float = 1.0,
           to_canvas: np.ndarray | None = None) -> GradientPaint:
    geo = geometry if geometry is not None else (LINEAR if kind == "linear" else RADIAL)
    g = Gradient("g", kind, stops, "userSpaceOnUse", np.eye(3), "pad", geo)
    return GradientPaint(g, np.eye(3) if to_canvas is None else to_canvas, opacity)


def _shape(fill_paint: GradientPaint | None = None, stroke_paint: GradientPaint | None = None,
           **attributes: str) -> SimpleNamespace:
    """A shape with these SVG attributes (``fill_opacity`` for ``fill-opacity``) and gradient paints."""
    return SimpleNamespace(attributes={k.replace("_", "-"): v for k, v in attributes.items()},
                           paint=ShapePaint(fill=fill_paint, stroke=stroke_paint))


def test_static_values_and_the_transform_that_moves_nothing() -> None:
    assert static([1, 2]) == {"a": 0, "k": [1, 2]}
    assert static_transform(40) == {"a": {"a": 0, "k": [0, 0]}, "p": {"a": 0, "k": [0, 0]},
                                    "s": {"a": 0, "k": [100, 100]}, "r": {"a": 0, "k": 0}, "o": {"a": 0, "k": 40}}
    assert static_transform()["o"] == {"a": 0, "k": 100}


def test_keyframed_holds_frame_k_at_t_k_linearly_and_closes_the_loop() -> None:
    assert keyframed([3, 3, 3]) == {"a": 0, "k": 3} and keyframed([5]) == {"a": 0, "k": 5}
    assert keyframed([[1, 2]] * 2) == {"a": 0, "k": [1, 2]}
    doc = keyframed([1.0, 2.0, 4.0], wrap=True)
    assert doc["a"] == 1
    assert doc["k"] == [{"t": 0, "s": [1.0], "i": LINEAR_IN, "o": LINEAR_OUT},
                        {"t": 1, "s": [2.0], "i": LINEAR_IN, "o": LINEAR_OUT},
                        {"t": 2, "s": [4.0], "i": LINEAR_IN, "o": LINEAR_OUT}, {"t": 3, "s": [1.0]}]
    assert LINEAR_IN == {"x": [1], "y": [1]} and LINEAR_OUT == {"x": [0], "y": [0]}
    unwrapped = keyframed([[0, 1], [2, 3]])
    assert [k["s"] for k in unwrapped["k"]] == [[0, 1], [2, 3], [0, 1]]


def test_num_reads_the_first_number_else_the_default_and_rounded_has_no_negative_zero() -> None:
    assert num({"w": "3 1"}, "w", 1.0) == 3.0
    assert num({}, "w", 1.5) == 1.5 and num({"w": "none"}, "w", 2.5) == 2.5 and num({"w": "1e999"}, "w", 0.5) == 0.5
    out = rounded(np.array([[-0.0001, 1.23456], [2.5e-5, -7.0]]), 3)
    assert out == [[0.0, 1.235], [0.0, -7.0]]
    assert math.copysign(1.0, out[0][0]) == 1.0


def test_gradient_of_is_none_for_a_flat_colour_or_a_gradient_without_stops() -> None:
    grad = _paint()
    assert gradient_of(_shape(fill_paint=grad), "fill") is grad
    assert gradient_of(_shape(fill_paint=grad), "stroke") is None
    assert gradient_of(_shape(stroke_paint=grad), "stroke") is grad
    assert gradient_of(_shape(fill_paint=_paint(stops=())), "fill") is None
    one = _paint(stops=TWO[:1])  # a paint still (not drawable: the shape gets its mean colour later)
    assert gradient_of(_shape(fill_paint=one), "fill") is one
    assert gradient_of(SimpleNamespace(attributes={}), "fill") is None


@pytest.mark.parametrize("kind", ["linear", "radial"])
def test_a_gradient_is_drawable_unless_degenerate_or_its_map_collapses(kind: str) -> None:
    maps = np.stack([np.eye(3), np.diag([2.0, 0.5, 1.0])])
    assert drawable_gradient(_paint(kind), maps)
    assert drawable_gradient(_paint(kind), maps * 1e-5)  # small but not collapsed: relative to its scale
    assert drawable_gradient(_paint(kind), np.stack([np.diag([1e3, 1e3, 1.0]), np.diag([1e-4, 1e-4, 1.0])]))
    far = np.diag([1e-3, 1e-3, 1.0])
    far[:2, 2] = 100.0  # a small part far from the origin: the translation is no scale
    assert drawable_gradient(_paint(kind), far[None])
    assert not drawable_gradient(_paint(kind, stops=TWO[:1]), maps)
    bad = maps.copy()
    bad[1, 0, 2] = np.nan
    assert not drawable_gradient(_paint(kind), bad)
    flat = maps.copy()
    flat[1, :2, :2] = [[1.0, 2.0], [2.0, 4.0]]  # a line
    assert not drawable_gradient(_paint(kind), flat)
    thin = maps.copy()
    thin[1, :2, :2] = [[1000.0, 0.0], [0.0, 1e-7]]  # collapsed for its scale, though its determinant is 1e-4
    assert not drawable_gradient(_paint(kind), thin)
    thin[1, 1, 1] = 1e-4
    assert drawable_gradient(_paint(kind), thin)
    if kind == "linear":
        assert drawable_gradient(_paint(kind, geometry=dict(LINEAR, x2=0.0, y2=10.0)), maps)  # a vertical axis
    zero = dict(LINEAR, x2=0.0) if kind == "linear" else dict(RADIAL, r=0.0)
    assert not drawable_gradient(_paint(kind, geometry=zero), maps)
    if kind == "radial":
        assert not drawable_gradient(_paint(kind, geometry={k: v for k, v in RADIAL.items() if k != "r"}), maps)


def test_fill_items_flat_and_gradient() -> None:
    flat = fill_item(_shape(fill="rgba(255,128,0,0.5)", fill_opacity="0.123456", fill_rule="evenodd"), None, 3)
    # the colour's alpha times fill-opacity, in % to 3 decimals
    assert flat == {"ty": "fl", "nm": "fill", "c": {"a": 0, "k": [1.0, 0.502, 0.0]}, "o": {"a": 0, "k": 6.173}, "r": 2}
    assert fill_item(_shape(), None, 3) == {"ty": "fl", "nm": "fill", "c": {"a": 0, "k": [0.0, 0.0, 0.0]},
                                            "o": {"a": 0, "k": 100.0}, "r": 1}  # black, nonzero by default
    assert fill_item(_shape(fill="none"), None, 3) is None
    stops = (GradientStop(0.0, (1.0, 0.5, 0.0), 1.0), GradientStop(0.54321, (0.0, 0.123456, 1.0), 0.654321))
    grad = _paint(stops=stops, opacity=0.87654321)
    frames = gradient_frames(grad, np.stack([np.eye(3)] * 2))
    item = fill_item(_shape(fill_paint=grad, fill_rule=" evenodd "), frames, 2)
    assert item is not None and item["ty"] == "gf" and item["nm"] == "fill" and item["r"] == 2
    assert item["o"] == {"a": 0, "k": 87.654}  # %, 3 decimals
    # offset, r, g, b per stop, then offset, opacity per stop when any is translucent
    assert item["g"] == {"p": 2, "k": {"a": 0, "k": [0.0, 1.0, 0.5, 0.0, 0.5432, 0.0, 0.1235, 1.0,
                                                     0.0, 1.0, 0.5432, 0.6543]}}  # 4 decimals
    assert item["t"] == 1 and item["s"] == {"a": 0, "k": [0.0, 0.0]} and item["e"] == {"a": 0, "k": [10.0, 0.0]}
    opaque = fill_item(_shape(fill_paint=_paint()), frames, 2)
    assert opaque is not None and opaque["g"]["k"]["k"] == [0.0, 1.0, 0.5, 0.0, 1.0, 0.0, 0.25, 1.0]


def test_stroke_items_width_caps_joins_miter_dashes_and_gradients() -> None:
    assert stroke_item(_shape(), None, 3) is None  # stroke "none" by default
    assert stroke_item(_shape(stroke="red", stroke_width="0"), None, 3) is None
    plain = stroke_item(_shape(stroke="rgba(10,0,255,0.5)", stroke_opacity="0.123456"), None, 3)
    # the colour to 4 decimals; its alpha times stroke-opacity in % to 3; width 1, butt, miter, limit 4
    assert plain == {"ty": "st", "nm": "stroke", "c": {"a": 0, "k": [0.0392, 0.0, 1.0]}, "o": {"a": 0, "k": 6.173},
                     "w": {"a": 0, "k": 1.0}, "lc": 1, "lj": 1, "ml": 4.0}
    red = stroke_item(_shape(stroke="red"), None, 3)
    assert red is not None and red["o"] == {"a": 0, "k": 100.0}
    for cap, lc in (("butt", 1), ("round", 2), ("square", 3), ("odd", 1)):
        for join, lj in (("miter", 1), ("miter-clip", 1), ("arcs", 1), ("round", 2), ("bevel", 3), ("odd", 1)):
            item = stroke_item(_shape(stroke="red", stroke_linecap=f" {cap} ", stroke_linejoin=f" {join} ",
                                      stroke_miterlimit="7.123456", stroke_width="2.345678"), None, 3)
            assert item is not None and (item["lc"], item["lj"], item["ml"], item["w"]) == (
                lc, lj, 7.1235, {"a": 0, "k": 2.3457}), (cap, join)
    dashed = stroke_item(_shape(stroke="red", stroke_dasharray="4 -1 2 1.23456", stroke_dashoffset="1.23456"), None, 3)
    assert dashed is not None and dashed["d"] == [  # the negative length dropped, an odd list repeated
        {"n": "d", "nm": "d", "v": {"a": 0, "k": 4.0}}, {"n": "g", "nm": "g", "v": {"a": 0, "k": 2.0}},
        {"n": "d", "nm": "d", "v": {"a": 0, "k": 1.2346}}, {"n": "g", "nm": "g", "v": {"a": 0, "k": 4.0}},
        {"n": "d", "nm": "d", "v": {"a": 0, "k": 2.0}}, {"n": "g", "nm": "g", "v": {"a": 0, "k": 1.2346}},
        {"n": "o", "nm": "o", "v": {"a": 0, "k": 1.2346}}]
    even = stroke_item(_shape(stroke="red", stroke_dasharray="3,1"), None, 3)
    assert even is not None and [d["v"]["k"] for d in even["d"]] == [3.0, 1.0, 0.0]
    short = stroke_item(_shape(stroke="red", stroke_dasharray="0.5 0.25"), None, 3)
    assert short is not None and [d["v"]["k"] for d in short["d"]] == [0.5, 0.25, 0.0]
    for none in ("0 0", "none", "-2"):
        item = stroke_item(_shape(stroke="red", stroke_dasharray=none), None, 3)
        assert item is not None and "d" not in item, none
    grad = _paint("radial", opacity=0.123456)
    moved = np.stack([np.eye(3), np.diag([2.0, 1.0, 1.0])])  # anisotropic: still a circle for a stroke
    gs = stroke_item(_shape(stroke_paint=grad, stroke_width="3"), moved, 3)
    assert gs is not None and gs["ty"] == "gs" and gs["nm"] == "stroke" and gs["t"] == 2
    assert gs["o"] == {"a": 0, "k": 12.346}
    assert gs["w"] == {"a": 0, "k": 3.0} and gs["lc"] == 1 and gs["g"]["p"] == 2
    radius = 5.0 * math.sqrt(2.0)  # r √|det L|
    assert gs["e"]["k"][1]["s"] == pytest.approx([radius, 0.0], abs=1e-3)
    # the focus 2 px off centre, scaled to 4 px: 100 · |f − c| / r in %
    assert [k["s"] for k in gs["h"]["k"]] == [[40.0], [round(400.0 / radius, 3)], [40.0]]
    assert stroke_item(_shape(stroke_paint=grad), None, 3) is None  # a gradient stroke without its moves: "none"


def test_group_transform_keys_rotation_signed_scale_and_position() -> None:
    theta = np.radians([170.123456, -170.123456])  # unwrapped: 170 → 190, not −170
    ratio = np.array([0.1234567, -0.25])
    u = np.stack([[[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]] for t in theta])
    group = np.concatenate([u * np.stack([np.ones(2), ratio], -1)[:, None, :], np.array([[[1.23456], [2.0]],
                                                                                            [[3.0], [4.0]]])], -1)
    tr = group_transform(group, 2)
    assert tr["ty"] == "tr" and tr["nm"] == "gradient frame" and tr["a"] == {"a": 0, "k": [0, 0]}
    assert tr["o"] == {"a": 0, "k": 100}
    assert [k["s"] for k in tr["r"]["k"]] == [[170.1235], [189.8765], [170.1235]]  # 4 decimals
    assert [k["s"] for k in tr["s"]["k"]] == [[100.0, 12.3457], [100.0, -25.0], [100.0, 12.3457]]
    assert [k["s"] for k in tr["p"]["k"]] == [[1.23, 2.0], [3.0, 4.0], [1.23, 2.0]]


def test_is_drawn_needs_visibility_a_paint_and_opacity() -> None:
    assert is_drawn(_shape())  # black fill by default
    assert not is_drawn(_shape(display=" none "))
    assert not is_drawn(_shape(visibility="hidden")) and not is_drawn(_shape(visibility="collapse "))
    assert is_drawn(_shape(visibility="visible"))
    assert not is_drawn(_shape(fill="none"))
    assert is_drawn(_shape(fill="none", stroke="red")) and not is_drawn(_shape(fill="none", stroke="red",
                                                                               stroke_width="0"))
    assert is_drawn(_shape(fill="none", stroke="red", stroke_width="0.5"))
    assert not is_drawn(_shape(opacity="0")) and is_drawn(_shape(opacity="0.01"))
    assert is_drawn(_shape(fill_paint=_paint(), fill="none"))
    assert is_drawn(_shape(stroke_paint=_paint(), fill="none"))


def test_radial_highlight_and_angle_keys() -> None:
    """The focus 2 px right of the centre of a radius-5 circle: highlight 40 %, angle 0°; turned
    170.1234° then −170.1234° (unwrapped to 189.8766°)."""
    turns = np.radians([0.0, 170.1234, -170.1234])
    maps = np.stack([np.array([[math.cos(t), -math.sin(t), 0.0], [math.sin(t), math.cos(t), 0.0], [0, 0, 1.0]])
                     for t in turns])
    item = fill_item(_shape(fill_paint=_paint("radial")), gradient_frames(_paint("radial"), maps), 3)
    assert item is not None and item["t"] == 2
    assert item["h"] == {"a": 0, "k": 40.0}
    assert [k["s"] for k in item["a"]["k"]] == [[0.0], [170.123], [189.877], [0.0]]  # 3 decimals


def test_a_map_exactly_at_the_collapse_bound_is_not_drawable() -> None:
    """``|det L|`` equal to ``1e-9`` times the largest entry squared counts as collapsed (found with numpy's own
    determinant, whose rounding differs from the exact product)."""
    at_bound = None
    for s in np.linspace(1.0, 2.0, 4001):
        for step in range(-4, 5):
            b = 1e-9 * s + step * np.spacing(1e-9 * s)
            m = np.diag([s, b, 1.0])
            if abs(np.linalg.det(m[:2, :2])) == 1e-9 * s * s:
                at_bound = m
                break
        if at_bound is not None:
            break
    assert at_bound is not None
    for kind in ("linear", "radial"):
        assert not drawable_gradient(_paint(kind), at_bound[None])
        above = at_bound.copy()
        above[1, 1] = np.nextafter(above[1, 1], 1.0) * (1 + 1e-12)
        assert drawable_gradient(_paint(kind), above[None])


@pytest.mark.parametrize(("focus", "radius", "highlight"),
                         [(0.0, 5.0, 0.0), (5.0, 5.0, 99.0), (12.5, 5.0, 99.0), (0.25, 0.5, 50.0), (1e-3, 0.01, 10.0)])
def test_the_highlight_is_the_focus_distance_in_percent_of_the_radius_clipped_to_99(
        focus: float, radius: float, highlight: float) -> None:
    """A centred focus is 0 %, one on or outside the circle 99 %; a circle under 1 px keeps its own radius."""
    grad = _paint("radial", geometry=dict(RADIAL, r=radius, fx=focus))
    cases = ((True, np.eye(3)[None]), (True, np.diag([1.0, 3.0, 1.0])[None]), (False, np.eye(3)[None]))
    for allow_group, maps in cases:
        frames = gradient_frames(grad, maps, allow_group=allow_group)
        assert frames.highlight is not None
        assert frames.highlight[0] == pytest.approx(highlight, abs=1e-9), (allow_group, maps)


def test_zero_length_dashes_are_kept() -> None:
    """A dash of length 0 with round caps draws dots: ``0 2`` stays ``0 2`` (only negative lengths go)."""
    dots = stroke_item(_shape(stroke="red", stroke_dasharray="0 2", stroke_linecap="round"), None, 3)
    assert dots is not None and [(d["n"], d["v"]["k"]) for d in dots["d"]] == [("d", 0.0), ("g", 2.0), ("o", 0.0)]
