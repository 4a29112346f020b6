"""User mistakes and hostile files in clipart loading raise one-line InputErrors."""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from flexiclip.clipart.load import layer_textures, load
from flexiclip.svg.document import parse_svg_shapes
from flexiclip.svg.source import to_string
from flexiclip.errors import FlexiClipError, InputError, RigError
from flexiclip.rig.rig import Layer, Rig

NS = 'xmlns="http://www.w3.org/2000/svg"'
RIG = Rig(np.array([[32.0, 32.0]]), np.zeros((0, 2), np.int64))


def write(tmp_path: Path, name: str, content: str | bytes) -> Path:
    p = tmp_path / name
    p.write_bytes(content.encode() if isinstance(content, str) else content)
    return p


def raises(exc: type[FlexiClipError], match: str, path: Path, **kwargs: object) -> FlexiClipError:
    with pytest.raises(exc, match=match) as info:
        load(path, size=64, supersample=1, rig=RIG, **kwargs)  # type: ignore[arg-type]
    assert "\n" not in str(info.value)
    return info.value


def test_missing_file(tmp_path: Path) -> None:
    raises(InputError, "file not found", tmp_path / "nope.svg")


@pytest.mark.parametrize("name", ["pic.gif", "notes.txt", "noext"])
def test_unsupported_extension_names_the_supported_ones(tmp_path: Path, name: str) -> None:
    err = raises(InputError, "unsupported file type", write(tmp_path, name, "x"))
    assert ".svg" in str(err) and ".png" in str(err) and ".jpeg" in str(err)


def test_svg_that_is_not_xml(tmp_path: Path) -> None:
    raises(InputError, "not a well-formed XML", write(tmp_path, "a.svg", "this is <not> xml"))


def test_png_that_is_not_an_image(tmp_path: Path) -> None:
    raises(InputError, "not a readable PNG/WebP/JPEG image", write(tmp_path, "a.png", b"\x89PNG but not really"))


def test_billion_laughs_is_refused_quickly(tmp_path: Path) -> None:
    lol = "".join(f'<!ENTITY lol{i} "{f"&lol{i - 1};" * 10}">' for i in range(1, 10))
    doc = f'<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY lol0 "lol">{lol}]><svg {NS}><text>&lol9;</text></svg>'
    t0 = time.perf_counter()
    raises(InputError, "DOCTYPE/entity", write(tmp_path, "bomb.svg", doc))
    assert time.perf_counter() - t0 < 1.0


@pytest.mark.parametrize(
    "element",
    ['<image href="file:///etc/passwd" width="10" height="10"/>', '<use href="other.svg#shape"/>',
     '<use xlink:href="https://example.com/a.svg#b" xmlns:xlink="http://www.w3.org/1999/xlink"/>',
     '<filter id="f"><feImage href="https://example.com/a.png"/></filter>'],
)
def test_external_reference_is_refused(tmp_path: Path, element: str) -> None:
    raises(InputError, "external reference", write(tmp_path, "ext.svg", f"<svg {NS}>{element}</svg>"))


RECT = '<rect id="rect1" width="10" height="10" fill="#080"/>'


@pytest.mark.parametrize("element", [
    f'<a href="https://www.w3.org/TR/SVG/">{RECT}</a>',  # a hyperlink on a shape loads nothing
    f'<radialGradient id="g" xlink:href="rect1" xmlns:xlink="http://www.w3.org/1999/xlink"/>{RECT}',  # invalid
    f'<a xmlns:d="http://www.w3.org/1999/xlink" d:href="https://example.com/">{RECT}</a>',  # other prefix
    f'<a xmlns="http://example.org/notsvg" href="https://example.com/"/>{RECT}',  # another namespace
])
def test_links_that_load_nothing_are_accepted(tmp_path: Path, element: str) -> None:
    clip = load(write(tmp_path, "link.svg", f'<svg {NS} viewBox="0 0 10 10">{element}</svg>'), size=16)
    assert len(clip.shapes) == 1
    kept = to_string(clip.source.root)
    assert 'href="https' not in kept and 'href="rect1' not in kept  # what resvg gets has no link left


def test_over_size_limit(tmp_path: Path) -> None:
    body = '<path d="M0 0 L 10 10"/>' * 20
    err = raises(InputError, "SVG limit", write(tmp_path, "big.svg", f"<svg {NS}>{body}</svg>"), max_svg_bytes=100)
    assert "max_svg_bytes" in str(err)


def test_too_many_path_commands(tmp_path: Path) -> None:
    path = '<path d="M0 0 L 10 10 L 20 0 Z"/>'
    raises(InputError, "more than 10 path commands", write(tmp_path, "p.svg", f"<svg {NS}>{path * 3}</svg>"),
           max_path_commands=10)
    poly = '<polygon points="' + " ".join(f"{i},{i % 7}" for i in range(50)) + '"/>'
    raises(InputError, "path commands", write(tmp_path, "q.svg", f"<svg {NS}>{poly}</svg>"), max_path_commands=20)
    # commands created by <use> expansion are counted too
    uses = '<defs><path id="p" d="M0 0 L 5 5 L 9 0 Z"/></defs>' + '<use href="#p"/>' * 5
    raises(InputError, "path commands", write(tmp_path, "u.svg", f"<svg {NS}>{uses}</svg>"), max_path_commands=12)


HUGE = {
    "rect-width": '<rect x="10" y="10" width="1e308" height="20"/>',
    "path-coordinates": '<path d="M 1e300 1e300 L 10 10 L 20 5 Z"/>',
    "arc-radius": '<path d="M 0 0 A 1e300 1e300 0 0 1 10 10 Z"/>',
    "circle-radius": '<circle cx="30" cy="30" r="1e308"/>',
    "transform": '<rect width="9" height="9" transform="scale(1e300)"/>',
    "nested-svg": '<svg x="1e308" width="9" height="9"><rect width="5" height="5"/></svg>',
}


@pytest.mark.parametrize("body", HUGE.values(), ids=HUGE.keys())
def test_huge_coordinates_are_one_error_naming_the_file_and_no_overflow_warning(tmp_path: Path, body: str) -> None:
    path = write(tmp_path, "huge.svg", f'<svg {NS} viewBox="0 0 64 64"><rect width="30" height="30"/>{body}</svg>')
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's overflow RuntimeWarning would fail the load here
        raises(InputError, r"^huge\.svg: .* out of range", path)


@pytest.mark.parametrize("head", ['viewBox="0 0 1e308 1e308"', 'width="1e308" height="1e308"',
                                  'viewBox="0 0 1e-300 1e-300"'])
def test_huge_or_tiny_view_boxes_are_one_error_and_no_overflow_warning(tmp_path: Path, head: str) -> None:
    path = write(tmp_path, "box.svg", f'<svg {NS} {head}><rect width="30" height="30"/></svg>')
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        raises(InputError, r"^box\.svg: .* out of range", path)


def test_arc_of_vanishing_radii_is_drawn_up_to_the_arc(tmp_path: Path) -> None:
    doc = f'<svg {NS} viewBox="0 0 64 64"><path d="M 8 8 L 40 8 A 1e-300 1e-300 0 0 1 40 40 Z"/></svg>'
    shapes = parse_svg_shapes(doc.encode(), 64)  # svgelements divides by the radii: the part before is kept
    assert len(shapes) == 1 and shapes[0].commands.startswith("ML")


def test_exponential_use_expansion_is_refused_quickly() -> None:
    levels = ['<g id="l0"><path d="M0 0"/></g>']
    for i in range(1, 12):
        levels.append(f'<g id="l{i}">' + f'<use href="#l{i - 1}"/>' * 10 + "</g>")
    doc = f"<svg {NS}><defs>{''.join(levels)}</defs><use href=\"#l11\"/></svg>".encode()
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="elements|path commands"):
        parse_svg_shapes(doc, 64, "nested.svg", max_commands=5_000)
    assert time.perf_counter() - t0 < 2.0


def test_self_referencing_use_terminates() -> None:
    doc = f'<svg {NS} viewBox="0 0 64 64"><g id="a"><path d="M1 1 L 2 2"/><use href="#a"/></g></svg>'.encode()
    assert len(parse_svg_shapes(doc, 64)) == 1


def test_empty_svg(tmp_path: Path) -> None:
    raises(InputError, "empty or fully transparent", write(tmp_path, "e.svg", f"<svg {NS} viewBox='0 0 10 10'/>"))
    hidden = f'<svg {NS} viewBox="0 0 10 10"><path d="M1 1 L 5 5" fill="none"/></svg>'
    raises(InputError, "empty or fully transparent", write(tmp_path, "f.svg", hidden))


def test_fully_transparent_svg(tmp_path: Path) -> None:
    doc = f'<svg {NS} viewBox="0 0 10 10"><g opacity="0"><rect width="8" height="8" fill="red"/></g></svg>'
    raises(InputError, "empty or fully transparent", write(tmp_path, "t.svg", doc))


def test_fully_transparent_png(tmp_path: Path) -> None:
    from PIL import Image

    Image.fromarray(np.zeros((8, 8, 4), np.uint8), "RGBA").save(tmp_path / "clear.png")
    raises(InputError, "empty or fully transparent", tmp_path / "clear.png")


@pytest.mark.parametrize("kwargs", [{"size": 0}, {"size": 2.5}, {"supersample": 0}, {"size": 4096, "supersample": 4}])
def test_bad_size_options(tmp_path: Path, kwargs: dict[str, float]) -> None:
    f = write(tmp_path, "ok.svg", f'<svg {NS}><rect width="8" height="8"/></svg>')
    with pytest.raises(InputError, match="size|supersample") as info:
        load(f, rig=RIG, **kwargs)  # type: ignore[arg-type]
    assert "\n" not in str(info.value)


def test_layer_index_out_of_range_and_raster_layers() -> None:
    shapes = parse_svg_shapes(f'<svg {NS} viewBox="0 0 64 64"><rect width="8" height="8"/></svg>'.encode(), 64)
    rig = Rig(np.array([[1.0, 1.0]]), np.zeros((0, 2), np.int64), [Layer("a", [0], [0]), Layer("b", [3], [0])])
    with pytest.raises(RigError, match="layer shape index 3 is out of range"):
        layer_textures(shapes, rig, 64, 1)


def test_raster_with_several_layers_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from PIL import Image

    import flexiclip.rig.resolve as resolve

    img = np.zeros((8, 8, 4), np.uint8)
    img[2:6, 2:6] = 255
    Image.fromarray(img, "RGBA").save(tmp_path / "r.png")
    layered = Rig(np.array([[1.0, 1.0]]), np.zeros((0, 2), np.int64), [Layer("a", [], [0]), Layer("b", [], [0])])
    monkeypatch.setattr(resolve, "resolve_rig", lambda *a, **k: layered)
    raises(RigError, "layers need a vector", tmp_path / "r.png")


def test_rgb_floats_and_a_path_without_moveto_load(tmp_path: Path) -> None:
    # two files of resvg's test suite that crashed the parser (ValueError, TypeError)
    doc = (f'<svg {NS} viewBox="0 0 64 64"><rect width="64" height="64" fill="rgb(0.8, 127.5, 14.2)"/>'
           '<path fill="red" d="A 5 5 0 0 1 50 50"/></svg>')
    clip = load(write(tmp_path, "a.svg", doc), size=64, supersample=1, rig=RIG)
    assert clip.shapes[0].attributes["fill"] == "#01800e"
    assert clip.shapes[1].points.shape[0] == 0  # no moveto: nothing drawn, as resvg does
    px = clip.textures[0][32, 32]
    assert np.allclose(px, [1 / 255, 128 / 255, 14 / 255, 1.0], atol=0.5 / 255)


def test_an_unexpected_parser_failure_is_a_one_line_input_error(tmp_path: Path,
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    import flexiclip.svg.document as document

    def broken(*_: object, **__: object) -> None:
        raise TypeError("unsupported operand type(s) for -: 'NoneType' and 'float'\nsecond line")

    monkeypatch.setattr(document, "parse_svg_safely", broken)
    err = raises(InputError, "a.svg: cannot be read .TypeError in the SVG parser",
                 write(tmp_path, "a.svg", f'<svg {NS}><rect width="9" height="9"/></svg>'))
    assert "second line" in str(err) and "please report" in str(err)


def test_an_unexpected_parser_failure_exits_2_at_the_cli(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    import flexiclip.svg.document as document
    from flexiclip.cli import main

    def broken(*_: object, **__: object) -> None:
        raise ValueError("invalid literal for int() with base 10: '0.8'")

    monkeypatch.setattr(document, "parse_svg_safely", broken)
    svg = write(tmp_path, "a.svg", f'<svg {NS} viewBox="0 0 9 9"><rect width="9" height="9"/></svg>')
    code = main(["prepare", str(svg), "--out", str(tmp_path / "out")])
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert code == 2
    assert len(lines) == 1 and lines[0].startswith("flexiclip: error: a.svg: cannot be read (ValueError"), lines
