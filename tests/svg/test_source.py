"""Textures from the source document (paint servers, filters, masks, images) and the parsed gradients."""

from __future__ import annotations

import base64
import io
from pathlib import Path

import numpy as np
import pytest
import resvg_py
from PIL import Image

from flexiclip.svg.canvas import apply_affine
from flexiclip.clipart.load import layer_textures, load
from flexiclip.svg.document import parse_svg_document
from flexiclip.svg.geometry import curve_bounds
from flexiclip.svg.source import sanitise, to_string
from flexiclip.svg.security import parse_svg_safely
from flexiclip.errors import InputError
from flexiclip.metrics.svg_fidelity import mae_255, reference_render, svg_fidelity
from flexiclip.rig.rig import Layer, Rig
from flexiclip.mesh.build_mesh import build_mesh

from tests._support.cliparts import PAINT, repo_svgs, shared_clipart_cases

NS = 'xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink"'
LIMIT = 1.0  # mean |Δ| of premultiplied RGBA, in 1/255


def png_data_uri(w: int, h: int, mode: str = "RGBA") -> str:
    buf = io.BytesIO()
    Image.new(mode, (w, h), 1 if mode == "1" else (200, 30, 30, 255)).save(buf, "PNG")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()


@pytest.mark.parametrize("path", repo_svgs() + [c.svg for c in shared_clipart_cases()], ids=lambda p: p.name)
def test_texture_matches_resvg_of_the_original(path: Path) -> None:
    result = svg_fidelity(path, size=128, supersample=2, vector=False)
    assert result["texture"] <= LIMIT, result


def test_paint_set_needs_the_source_document() -> None:
    """The test set is not flat art: the flattened shapes alone miss its paint by far."""
    flat = {p.name: svg_fidelity(p, 64, 2, vector=False)["flat_texture"] for p in PAINT.glob("*.svg")}
    assert sum(v > LIMIT for v in flat.values()) >= 6, flat


def test_reference_render_is_resvg_of_the_untouched_file() -> None:
    """For a square document the reference is exactly resvg's own render of the file."""
    path = PAINT / "orb_3d.svg"
    direct = resvg_py.svg_to_bytes(svg_path=str(path), width=256, height=256)
    rgba = np.asarray(Image.open(io.BytesIO(bytes(direct))).convert("RGBA"), np.float32) / 255.0
    rgba[..., :3] *= rgba[..., 3:4]
    assert mae_255(reference_render(path.read_bytes(), 256), rgba) < 0.05


def test_gradients_resolve_href_units_and_transforms() -> None:
    doc = parse_svg_document((PAINT / "octopus_gradient.svg").read_bytes(), 240)
    head, legs = doc.shapes[0].paint, doc.shapes[1].paint
    assert head is not None and legs is not None and head.fill is not None and legs.fill is not None
    g = head.fill.gradient
    assert g.kind == "linear" and g.units == "objectBoundingBox" and len(g.stops) == 2  # stops via xlink:href
    assert g.geometry == {"x1": 0.0, "y1": 0.0, "x2": 1.0, "y2": 1.0}
    np.testing.assert_allclose(g.stops[1].color, (1.0, 0x4F / 255, 0x8B / 255))
    lg = legs.fill.gradient
    assert lg.spread == "reflect" and lg.geometry["y2"] == 1.0 and lg.geometry["x2"] == 0.0
    # to_canvas = canvas · bbox · scale(1, 0.5): the unit square's corners land on the leg's box
    box = curve_bounds(doc.shapes[1].commands, doc.shapes[1].points, samples=256)
    corners = apply_affine(legs.fill.to_canvas, np.array([[0.0, 0.0], [1.0, 2.0]]))
    np.testing.assert_allclose(corners, box.reshape(2, 2), atol=1e-6)
    assert doc.shapes[1].paint.stroke is None and doc.shapes[-1].paint is None  # flat stroke, flat pupil
    user = parse_svg_document((PAINT / "orb_3d.svg").read_bytes(), 128).shapes[0].paint.fill
    assert user.gradient.kind == "radial" and user.gradient.units == "userSpaceOnUse"
    np.testing.assert_allclose(apply_affine(user.to_canvas, np.array([[48.0, 40.0]])), [[48.0, 40.0]])


def test_sanitised_document_references_nothing_outside_it() -> None:
    ok_png = png_data_uri(4, 4)
    huge_png = png_data_uri(5000, 4000, "1")  # tiny file, 20 megapixels decoded
    def svg_uri(body: str, mime: str = "image/svg+xml") -> str:
        return f"data:{mime};base64," + base64.b64encode(f"<svg {NS}>{body}</svg>".encode()).decode()

    inner_svg = svg_uri('<rect width="1" height="1" fill="url(http://e.com/p.svg#g)"/>', mime="")  # sniffed
    evil_svg = svg_uri('<image width="1" height="1" href="http://e.com/track.png"/>')
    svg = (f'<svg {NS} viewBox="0 0 10 10"><style>@import "x.css"; .a {{ fill: url(http://e.com/p.svg#g) }}'
           f'@font-face {{ font-family: F; src: url(f.woff) }}</style>'
           f'<rect class="a" width="5" height="5" filter="url(other.svg#f)" style="mask: url( \'m.svg#m\' )"/>'
           f'<image id="ok" width="2" height="2" href="{ok_png}"/>'
           f'<image id="huge" width="2" height="2" href="{huge_png}"/>'
           f'<image id="nested" width="2" height="2" xlink:href="{inner_svg}"/>'
           f'<use href="#ok" x="3"/></svg>')
    root = parse_svg_safely(svg.encode())
    sanitise(root)
    text = to_string(root)
    for bad in ("e.com", "x.css", "f.woff", "other.svg", "m.svg", "@import", "@font-face"):
        assert bad not in text, bad
    images = {el.get("id"): el for el in root.iter() if str(el.tag).endswith("image")}
    assert images["ok"].get("href") == ok_png
    assert images["huge"].get("href") is None
    kept = images["nested"].get("{http://www.w3.org/1999/xlink}href")  # an embedded SVG, itself sanitised
    assert kept is not None and kept.startswith("data:image/svg+xml;base64,")
    inner = base64.b64decode(kept.split(",", 1)[1]).decode()
    assert "<rect" in inner and "e.com" not in inner
    evil = parse_svg_safely(f'<svg {NS}><image width="2" height="2" href="{evil_svg}"/></svg>'.encode())
    with pytest.raises(InputError, match=r"embedded SVG image\): external reference 'http://e.com/track.png'"):
        sanitise(evil)  # an embedded SVG that loads a file refuses the clipart, as the clipart itself would be
    assert 'href="#ok"' in text  # internal references stay


def test_embedded_image_is_in_the_texture_and_the_mesh(tmp_path: Path) -> None:
    img = png_data_uri(8, 8)
    path = tmp_path / "img.svg"
    path.write_text(f'<svg {NS} viewBox="0 0 64 64"><rect x="4" y="4" width="20" height="20" fill="#08f"/>'
                    f'<image x="34" y="34" width="24" height="24" href="{img}"/></svg>')
    clip = load(path, size=64, supersample=2)
    assert clip.texture[2 * 46, 2 * 46, 3] > 0.99 and clip.texture[2 * 46, 2 * 46, 0] > 0.7
    mesh = build_mesh(clip)
    from shapely.geometry import Point, Polygon
    from shapely.ops import unary_union

    covered = unary_union([Polygon(mesh.vertices[f]) for f in mesh.faces])
    assert covered.contains(Point(46, 46)) and covered.contains(Point(14, 14))


def test_silhouette_holds_what_strokes_and_filters_paint() -> None:
    """Every texel the drop shadow and the thick strokes paint (down to 1/255 coverage) is inside the mesh."""
    from shapely import contains_xy
    from shapely.ops import unary_union
    from shapely.geometry import Polygon

    clip = load(PAINT / "drop_shadow_fish.svg", size=96, supersample=2)
    alpha = clip.alpha
    mesh = build_mesh(clip)
    covered = unary_union([Polygon(mesh.vertices[f]) for f in mesh.faces]).buffer(1e-6)
    ys, xs = np.nonzero(alpha >= 1.0 / 255)
    inside = contains_xy(covered, (xs + 0.5) / 2, (ys + 0.5) / 2)
    assert inside.all(), f"{(~inside).sum()} painted texels outside the mesh"
    shapes_only = parse_svg_document((PAINT / "drop_shadow_fish.svg").read_bytes(), 96).shapes
    lowest = max(float(curve_bounds(s.commands, s.points)[3]) for s in shapes_only)
    assert (ys.max() + 0.5) / 2 > lowest + 2  # the shadow paints below the fill, and that is meshed too


def test_layers_hide_the_other_layers_but_keep_defs_and_filters() -> None:
    data = (PAINT / "drop_shadow_fish.svg").read_bytes()
    doc = parse_svg_document(data, 96)
    rig = Rig(keypoints=np.zeros((0, 2)), edges=np.zeros((0, 2), np.int64),
              layers=[Layer("body", [0, 1], []), Layer("eye", [2, 3], [])])
    tex = layer_textures(doc.shapes, rig, 96, 2, source=doc.source)
    whole = doc.source.render(96, 2)
    body, eye = tex
    # the eye layer draws only the eye (no shadow, no gradient body), the body layer keeps its shadow
    assert eye[..., 3].sum() < 0.05 * whole[..., 3].sum()
    ys, xs = np.nonzero(body[..., 3] > 0.02)
    assert ys.max() > 2 * curve_bounds(doc.shapes[0].commands, doc.shapes[0].points)[3] + 4  # its drop shadow
    composite = eye + body * (1.0 - eye[..., 3:4])
    assert mae_255(composite, whole) < 0.05
