"""clip: a clip or mask child's geometry by element type, attribute defaults and percentages."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from flexiclip.export.lottie.clip import _geometry
from flexiclip.svg.geometry import ellipse_commands, path_commands, poly_commands, rect_commands

SVG = "{http://www.w3.org/2000/svg}"


def _same(el: ET.Element, commands: tuple[str, list]) -> None:
    got = _geometry(el)
    assert got is not None, el.tag
    cmds, pts = got
    assert cmds == commands[0] and pts.dtype == np.float64
    np.testing.assert_array_equal(pts, np.asarray(commands[1], dtype=np.float64).reshape(-1, 2))


@pytest.mark.parametrize("ns", ["", SVG])
def test_each_clip_child_type_gives_its_svg_geometry(ns: str) -> None:
    def el(tag: str, **attrs: str) -> ET.Element:
        return ET.Element(ns + tag, {k.rstrip("_"): v for k, v in attrs.items()})

    _same(el("path", d="M 1 2 L 30 4 Q 40 40 5 30 Z"), path_commands("M 1 2 L 30 4 Q 40 40 5 30 Z"))
    _same(el("rect", x="5", y="6", width="50%", height="20"), rect_commands(5, 6, 50, 20, 0, 0))
    _same(el("rect", width="40", height="20"), rect_commands(0, 0, 40, 20, 0, 0))  # x, y default 0
    _same(el("rect", width="40", height="20", rx="10%"), rect_commands(0, 0, 40, 20, 10, 10))  # one radius: both
    _same(el("rect", width="40", height="20", ry="3"), rect_commands(0, 0, 40, 20, 3, 3))
    _same(el("rect", width="40", height="20", ry="5%"), rect_commands(0, 0, 40, 20, 5, 5))
    _same(el("rect", width="40", height="20", rx="2", ry="5"), rect_commands(0, 0, 40, 20, 2, 5))
    _same(el("circle", cx="50", cy="40", r="25%"), ellipse_commands(50, 40, 25, 25))
    _same(el("circle", r="7"), ellipse_commands(0, 0, 7, 7))
    _same(el("ellipse", cx="10", cy="20", rx="30", ry="15"), ellipse_commands(10, 20, 30, 15))
    _same(el("polygon", points="0,0 10,0 10,10"), poly_commands([0, 0, 10, 0, 10, 10], closed=True))
    _same(el("polyline", points="0,0 10,0 10,10"), poly_commands([0, 0, 10, 0, 10, 10], closed=False))
    for nothing in (el("text"), el("path", d=""), el("path"), el("rect", width="0", height="5"), el("circle"),
                    el("polygon")):
        assert _geometry(nothing) is None, nothing.tag


CLIP_AND_MASK = """<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">
  <defs><clipPath id="win" transform="translate(2 1)"><circle cx="50" cy="50" r="30"/>
    <rect x="70" y="70" width="20" height="10" transform="translate(-1 0)"/>
    <rect x="0" y="0" width="5" height="5" display="none"/><text>not a shape</text></clipPath>
  <mask id="fade" maskUnits="userSpaceOnUse"><rect x="10" y="60" width="80" height="30" fill="#808080"/>
    <text>not a shape</text></mask></defs>
  <g clip-path="url(#win)"><rect x="0" y="0" width="100" height="100" fill="#2a7de1"/></g>
  <rect x="20" y="70" width="60" height="14" fill="#e0452b" mask="url(#fade)"/>
</svg>"""


def test_clip_masks_and_luma_mattes_hold_the_clip_geometry_moved_with_their_shapes(tmp_path) -> None:
    """Masks: one per subpath of each drawn clip child (a hidden one and a text skipped), in ``add`` mode, not
    inverted, opaque, closed, at the clip's and the child's transforms, moved by the shapes' fit (here a shift
    of (5, −3) px). Matte: a hidden layer above the masked shape holding the mask's children with their fill."""
    from flexiclip.clipart.load import load
    from flexiclip.export.lottie.document import lottie_animation
    from flexiclip.mesh.build_mesh import build_mesh

    (tmp_path / "c.svg").write_text(CLIP_AND_MASK, encoding="utf-8")
    clip = load(tmp_path / "c.svg", size=100)  # viewBox 100 at 100 px: user units are pixels
    mesh = build_mesh(clip)
    shift = np.array([5.0, -3.0])
    doc = lottie_animation(clip.shapes, mesh, np.stack([mesh.vertices, mesh.vertices + shift]), 100, 10.0,
                           source=clip.source)
    layers = doc["layers"]
    (masked,) = [layer for layer in layers if layer.get("masksProperties")]
    circle = ellipse_commands(50, 50, 30, 30)[1][::3]  # the four cubics' end points (the Bezier vertices)
    square = rect_commands(70, 70, 20, 10)[1]
    for mask, corners, move in zip(masked["masksProperties"], (circle, square), ([2, 1], [1, 1]), strict=True):
        assert (mask["nm"], mask["mode"], mask["inv"], mask["o"], mask["x"]) == (
            "clip win", "a", False, {"a": 0, "k": 100}, {"a": 0, "k": 0})
        keys = mask["pt"]["k"]
        rest = np.asarray(corners, dtype=np.float64).reshape(-1, 2)[: len(keys[0]["s"][0]["v"])] + move
        assert keys[0]["s"][0]["c"] is True
        np.testing.assert_allclose(np.sort(keys[0]["s"][0]["v"], axis=0), np.sort(rest, axis=0), atol=0.01)
        np.testing.assert_allclose(keys[1]["s"][0]["v"], np.asarray(keys[0]["s"][0]["v"]) + shift, atol=0.01)
    (matte_at,) = [i for i, layer in enumerate(layers) if layer.get("td") == 1]
    assert layers[matte_at + 1].get("tt") == 3  # the masked shape just below its matte
    (group,) = layers[matte_at]["shapes"]
    assert group["ty"] == "gr" and group["nm"] == "mask child"
    path, fill, transform = group["it"]
    assert path["ty"] == "sh" and path["nm"] == "mask path 0"
    np.testing.assert_allclose(path["ks"]["k"][0]["s"][0]["v"], [[10, 60], [90, 60], [90, 90], [10, 90]])
    np.testing.assert_allclose(path["ks"]["k"][1]["s"][0]["v"], np.array([[10, 60], [90, 60], [90, 90], [10, 90]])
                               + shift)
    assert fill["ty"] == "fl" and fill["c"] == {"a": 0, "k": [0.502, 0.502, 0.502]} and fill["o"]["k"] == 100.0
    assert transform["ty"] == "tr" and transform["p"] == {"a": 0, "k": [0, 0]}


def _document(svg: str, tmp_path, shift: tuple[float, float] = (5.0, -3.0)) -> list[dict]:
    from flexiclip.clipart.load import load
    from flexiclip.export.lottie.document import lottie_animation
    from flexiclip.mesh.build_mesh import build_mesh

    (tmp_path / "c.svg").write_text(svg, encoding="utf-8")
    clip = load(tmp_path / "c.svg", size=100)
    mesh = build_mesh(clip)
    doc = lottie_animation(clip.shapes, mesh, np.stack([mesh.vertices, mesh.vertices + shift]), 100, 10.0,
                           source=clip.source)
    return doc["layers"]


HEAD = '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">'


@pytest.mark.parametrize(("reference", "units", "masked"), [
    ('clip-path="url(#c)"', "", 2), ("style=\"clip-path: url('#c')\"", "", 2),
    ('clip-path="url(#c)"', 'clipPathUnits="userSpaceOnUse"', 2),
    ('clip-path="url(#c)"', 'clipPathUnits="objectBoundingBox"', 0), ('clip-path="url(#r)"', "", 0),
    ('clip-path="#c"', "", 0), ('clip-path="url(c)"', "", 0), ('clip-path="url( #c )"', "", 2),
    ('clip-path="inset(10%)"', "", 0)])
def test_which_references_give_masks(reference: str, units: str, masked: int, tmp_path) -> None:
    """By attribute or style declaration, with or without quotes, in user units: masks; in bounding-box units, to
    an element that is not a clip path, not a ``url(…)`` or one without ``#`` (a file, as resvg reads it): none.
    A hidden child first, and an open polyline (a dot beside keeps the drawing from being empty where the clip
    hides everything)."""
    layers = _document(HEAD + f"""<defs><clipPath id="c" {units}>
      <rect x="0" y="0" width="5" height="5" display="none"/>
      <polyline points="10,10 90,10 50,90"/><circle cx="50" cy="50" r="20"/></clipPath></defs>
      <rect id="r" x="0" y="0" width="100" height="100" fill="#2a7de1" {reference}/>
      <circle cx="95" cy="95" r="4" fill="#000"/></svg>""", tmp_path)
    masks = [m for layer in layers for m in layer.get("masksProperties", [])]
    assert len(masks) == masked
    if masked:
        assert [k["s"][0]["c"] for k in masks[0]["pt"]["k"]] == [True] * 3  # the polyline's region is closed
        np.testing.assert_allclose(masks[0]["pt"]["k"][0]["s"][0]["v"], [[10, 10], [90, 10], [50, 90]])


@pytest.mark.parametrize("units", ["", 'maskContentUnits="userSpaceOnUse"', 'maskContentUnits="objectBoundingBox"'])
def test_matte_children_in_order_with_their_transform_fill_and_opacity(units: str, tmp_path) -> None:
    """A text first (skipped), a child without fill (black), one with fill ``none`` (skipped), one with a
    transform and fill-opacity: the matte lists the top child first; bounding-box content units give no matte."""
    layers = _document(HEAD + f"""<defs><mask id="m" {units}><text>x</text>
      <rect x="10" y="10" width="20" height="20"/><rect x="0" y="0" width="90" height="90" fill="none"/>
      <rect x="0" y="0" width="10" height="10" fill="#ffffff" fill-opacity="0.5" transform="translate(40 50)"/>
      </mask></defs>
      <rect x="0" y="0" width="100" height="100" fill="#e0452b" mask="url(#m)"/>
      <circle cx="95" cy="95" r="4" fill="#000"/></svg>""", tmp_path)
    mattes = [layer for layer in layers if layer.get("td") == 1]
    if "objectBoundingBox" in units:
        assert mattes == []
        return
    (matte,) = mattes
    top, bottom = matte["shapes"]
    np.testing.assert_allclose(top["it"][0]["ks"]["k"][0]["s"][0]["v"], [[40, 50], [50, 50], [50, 60], [40, 60]])
    assert top["it"][1]["c"]["k"] == [1.0, 1.0, 1.0] and top["it"][1]["o"]["k"] == 50.0
    np.testing.assert_allclose(bottom["it"][0]["ks"]["k"][0]["s"][0]["v"], [[10, 10], [30, 10], [30, 30], [10, 30]])
    assert bottom["it"][1]["c"]["k"] == [0.0, 0.0, 0.0] and bottom["it"][1]["o"]["k"] == 100.0


def test_a_gradient_in_a_matte_is_a_gradient_fill(tmp_path) -> None:
    """``fill="url('#g')"`` on a mask child: a ``gf`` item whose axis is the gradient's, in user units."""
    layers = _document(HEAD + """<defs><linearGradient id="g" x1="0%" y1="0" x2="50%" y2="0"><stop offset="0"
      stop-color="#fff"/><stop offset="1" stop-color="#000"/></linearGradient>
      <mask id="m"><rect x="0" y="0" width="100" height="100" fill="url('#g')"/></mask></defs>
      <rect x="0" y="0" width="100" height="100" fill="#e0452b" mask="url(#m)"/></svg>""", tmp_path, (0.0, 0.0))
    (matte,) = [layer for layer in layers if layer.get("td") == 1]
    (child,) = matte["shapes"]
    fill = child["it"][1]
    assert fill["ty"] == "gf" and fill["t"] == 1
    np.testing.assert_allclose(fill["s"]["k"], [0.0, 0.0], atol=0.01)
    np.testing.assert_allclose(fill["e"]["k"], [50.0, 0.0], atol=0.01)


def _matte_fill(mask_children: str, tmp_path, defs: str = "") -> list[dict]:
    """The fill items of the matte of a square masked by a mask of ``mask_children``, top child first."""
    layers = _document(HEAD + f"""<defs>{defs}<mask id="m">{mask_children}</mask></defs>
      <rect x="0" y="0" width="100" height="100" fill="#e0452b" mask="url(#m)"/></svg>""", tmp_path, (0.0, 0.0))
    (matte,) = [layer for layer in layers if layer.get("td") == 1]
    return [child["it"][-2] for child in matte["shapes"]]


def test_a_css_rule_on_the_tag_of_a_mask_child_sets_its_fill(tmp_path) -> None:
    """``rect { fill: #fff }`` in a ``<style>``: the matte's rectangle is white (it would be black by default)."""
    (fill,) = _matte_fill('<rect x="0" y="0" width="50" height="50"/>', tmp_path,
                          defs="<style>rect { fill: #ffffff }</style>")
    assert fill["ty"] == "fl" and fill["c"]["k"] == [1.0, 1.0, 1.0]


def test_a_matte_gradient_in_user_space_reads_percentages_of_the_viewport(tmp_path) -> None:
    """``gradientUnits="userSpaceOnUse"`` with ``x2="50%" y2="20%"`` in a 100 × 100 viewBox: the axis ends at
    (50, 20) user units (the identity moves, so the gradient's end is its axis end)."""
    (fill,) = _matte_fill('<rect x="0" y="0" width="100" height="100" fill="url(#g)"/>', tmp_path, defs="""
      <linearGradient id="g" gradientUnits="userSpaceOnUse" x1="0" y1="0" x2="50%" y2="20%">
      <stop offset="0" stop-color="#fff"/><stop offset="1" stop-color="#000"/></linearGradient>""")
    assert fill["ty"] == "gf"
    np.testing.assert_allclose(fill["s"]["k"], [0.0, 0.0], atol=1e-3)
    np.testing.assert_allclose(fill["e"]["k"], [50.0, 20.0], atol=1e-3)


def test_a_mask_child_whose_gradient_is_missing_is_left_out(tmp_path) -> None:
    """``fill="url(#nothing)"`` (no such gradient, no fallback) paints nothing, as in SVG; the other child stays."""
    (fill,) = _matte_fill('<rect x="0" y="0" width="50" height="50" fill="url(#nothing)"/>'
                          '<rect x="50" y="50" width="50" height="50" fill="#ffffff"/>', tmp_path)
    assert fill["ty"] == "fl" and fill["c"]["k"] == [1.0, 1.0, 1.0]


def test_an_anisotropic_radial_matte_gradient_is_drawn_in_canvas_coordinates(tmp_path) -> None:
    """A matte fill has no group frame of its own: a radial gradient squashed by ``scale(1 0.5)`` is drawn as
    the circle of the same area about its canvas centre (50, 25), radius 20 · √0.5."""
    (fill,) = _matte_fill('<rect x="0" y="0" width="100" height="100" fill="url(#g)"/>', tmp_path, defs="""
      <radialGradient id="g" gradientUnits="userSpaceOnUse" cx="50" cy="50" r="20" gradientTransform="scale(1 0.5)">
      <stop offset="0" stop-color="#fff"/><stop offset="1" stop-color="#000"/></radialGradient>""")
    assert fill["ty"] == "gf" and fill["t"] == 2
    np.testing.assert_allclose(fill["s"]["k"], [50.0, 25.0], atol=1e-3)
    np.testing.assert_allclose(fill["e"]["k"], [50.0 + 20.0 * np.sqrt(0.5), 25.0], atol=0.01)


def test_a_clipped_dot_keeps_its_clip(tmp_path) -> None:
    """A round-capped zero-length stroke (a dot: two equal points) under a clip: its layer still gets the clip."""
    layers = _document(HEAD + """<defs><clipPath id="c"><rect x="0" y="0" width="12" height="100"/></clipPath></defs>
      <g clip-path="url(#c)"><path d="M 10 10 L 10 10" stroke="#000" stroke-width="6" stroke-linecap="round"/></g>
      <rect x="20" y="20" width="60" height="60" fill="#2a7de1"/></svg>""", tmp_path)
    (masked,) = [layer for layer in layers if layer.get("masksProperties")]
    (mask,) = masked["masksProperties"]
    np.testing.assert_allclose(mask["pt"]["k"][0]["s"][0]["v"], [[0, 0], [12, 0], [12, 100], [0, 100]], atol=1e-3)
