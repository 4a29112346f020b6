"""One depth order in every output: a part turned across another, both ways round.

The raster frames (``render_export_frames``), the frame SVGs, the animated SVG (at
each of its discrete frames) and the Lottie file (rlottie) must draw the same
picture, and where the turned part crosses the other one the part later in the
document is in front, whichever way it turned.
"""

from __future__ import annotations

import copy
import os
import sys
import json
import xml.etree.ElementTree as ET
from types import SimpleNamespace

import numpy as np
import pytest

from flexiclip.clipart.load import load
from flexiclip.export.lottie.document import lottie_animation, lottie_json
from flexiclip.export.svg.animated import animated_svg_string
from flexiclip.export.svg.frames import frame_svg_strings
from flexiclip.render.render_config import RenderConfig
from flexiclip.runs.write import render_export_frames
from flexiclip.svg.names import SVG_NS, local_tag
from flexiclip.svg.resvg_render import render_svg_string
from tests._support.lottie_tools import rlottie_frames
from tests._support.meshes import canvas_mesh

SIZE = 64
BODY = '<rect x="20" y="8" width="24" height="40" fill="#1f4fd0"/>'  # blue
ARM = '<rect x="46" y="24" width="14" height="6" fill="#d02020"/>'  # red, right of the body, pivot (46, 27)
PIVOT = np.array([46.0, 27.0])
#: Turn of the arm per frame (degrees; positive = clockwise on screen, y down).
TURNS = [0.0, 90.0, 170.0, -90.0, -170.0]


def over_white(rgba: np.ndarray) -> np.ndarray:
    """``(H, W, 3)`` in [0, 1] from premultiplied ``(H, W, 4)``."""
    return rgba[..., :3] + 1.0 - rgba[..., 3:]


def scene(tmp_path, arm_last: bool):
    body, arm = (BODY, ARM) if arm_last else (ARM, BODY)
    path = tmp_path / "figure.svg"
    path.write_text(f'<svg xmlns="{SVG_NS}" viewBox="0 0 {SIZE} {SIZE}">{body}{arm}</svg>', encoding="utf-8")
    clipart = load(path, size=SIZE)
    mesh = canvas_mesh(clipart.shapes, SIZE, "qa4")
    rest = mesh.vertices
    on_arm = rest[:, 0] > 45.0
    frames = []
    for deg in TURNS:
        a = np.radians(deg)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        v = rest.copy()
        v[on_arm] = (rest[on_arm] - PIVOT) @ rot.T + PIVOT
        frames.append(v)
    return clipart, mesh, np.stack(frames)


def animated_frame(doc: str, k: int) -> str:
    """The animated SVG as it shows at discrete frame ``k`` (each ``<animate>`` value ``k`` set)."""
    root = ET.fromstring(doc)
    root = copy.deepcopy(root)
    for parent in list(root.iter()):
        for child in list(parent):
            if local_tag(child) == "animate":
                parent.set(child.get("attributeName", "d"), child.get("values", "").split(";")[k])
                parent.remove(child)
    return ET.tostring(root, encoding="unicode")


@pytest.mark.parametrize("arm_last", [True, False], ids=["arm-in-front", "arm-behind"])
def test_one_depth_order_in_every_output(tmp_path, arm_last: bool) -> None:
    clipart, mesh, vertices = scene(tmp_path, arm_last)
    import torch

    cfg = SimpleNamespace(size=SIZE, fps=10, render=RenderConfig(size=SIZE), export_supersample=2)
    rgba = render_export_frames(cfg, clipart, mesh, torch.as_tensor(vertices, dtype=torch.float32)) / 255.0
    assert rgba.shape[-1] == 4 and rgba[:, 0, 0, 3].max() == 0.0  # straight RGBA, transparent corners
    raster = rgba[..., :3] * rgba[..., 3:] + 1.0 - rgba[..., 3:]  # over white
    texts = frame_svg_strings(clipart.shapes, mesh, vertices, SIZE, source=clipart.source)
    animated = animated_svg_string(clipart.shapes, mesh, vertices, SIZE, 10.0, source=clipart.source)
    lottie = rlottie_frames(lottie_json(lottie_animation(clipart.shapes, mesh, vertices, SIZE, 10.0,
                                                         source=clipart.source)), list(range(len(TURNS))), SIZE)
    for k, deg in enumerate(TURNS):
        svg = over_white(render_svg_string(texts[k], SIZE, SIZE))
        anim = over_white(render_svg_string(animated_frame(animated, k), SIZE, SIZE))
        assert np.abs(raster[k] - svg).mean() * 255 < 1.0, f"raster vs frame SVG at {deg}°"
        assert np.abs(anim - svg).mean() * 255 < 1.0, f"animated SVG vs frame SVG at {deg}°"
        assert np.abs(lottie[k] - raster[k]).mean() * 255 < 2.0, f"Lottie vs raster at {deg}°"
        if abs(deg) > 120:
            # the arm's middle (10 px along it) now lies over the body
            a = np.radians(deg)
            x, y = PIVOT + 10.0 * np.array([np.cos(a), np.sin(a)])
            pixel = raster[k, int(y), int(x)]
            front = (0.82, 0.13, 0.13) if arm_last else (0.12, 0.31, 0.82)
            assert np.abs(pixel - front).max() < 0.05, f"{deg}°: {pixel} is not the later shape's colour"
    assert json.loads(json.dumps(TURNS))  # both turning directions are covered
    assert min(TURNS) < 0 < max(TURNS)


def test_frame_documents_made_once_are_the_written_svgs_and_the_rasters(tmp_path) -> None:
    """write_run_folder makes the frame documents once: the SVG frames it writes from them are the
    files write_exports writes on its own, and the raster frames are resvg's pictures of them."""
    import torch

    from flexiclip.runs.write import export_frame_texts, write_exports
    from flexiclip.svg.resvg_render import render_svg_rgba8

    clipart, mesh, vertices = scene(tmp_path, True)
    cfg = SimpleNamespace(size=SIZE, fps=10, render=RenderConfig(size=SIZE), export_supersample=2, background="")
    v32 = torch.as_tensor(vertices, dtype=torch.float32)
    texts = export_frame_texts(clipart, mesh, v32, SIZE)
    assert texts is not None and len(texts) == len(TURNS)
    verts = v32.to(torch.float64).numpy()
    shared, alone = tmp_path / "shared", tmp_path / "alone"
    write_exports(cfg, clipart, mesh, verts, None, shared, kinds=("svg",), frame_texts=texts)
    write_exports(cfg, clipart, mesh, verts, None, alone, kinds=("svg",))
    names = sorted(p.name for p in (alone / "frames").glob("*.svg"))
    assert names == sorted(p.name for p in (shared / "frames").glob("*.svg")) and len(names) == len(TURNS)
    for name in names:
        assert (shared / "frames" / name).read_text() == (alone / "frames" / name).read_text()
    rgba = render_export_frames(cfg, clipart, mesh, v32, texts)
    picture = render_svg_rgba8((alone / "frames" / names[1]).read_text(), SIZE, SIZE)
    drawn = picture[..., 3] > 0
    assert np.array_equal(rgba[1][drawn], picture[drawn])
    raster = SimpleNamespace(shapes=[], source=None)
    assert export_frame_texts(raster, mesh, v32, SIZE) is None  # a raster clipart has no vector frames



def test_raster_writers_write_the_kinds_asked_and_the_png_frames(tmp_path) -> None:
    from flexiclip.runs.write import raster_writers

    def run(out, **kinds):  # type: ignore[no-untyped-def]
        written = [write() for write in raster_writers(cfg, frames, out, **kinds).values()]
        return dict(r for r in written if r is not None)

    frames = np.zeros((3, 16, 16, 4), dtype=np.uint8)
    frames[:, 4:12, 4:12] = (200, 40, 40, 255)
    cfg = SimpleNamespace(size=16, fps=10, background="")
    some = run(tmp_path / "some", kinds=("gif", "webp", "svg"))
    assert sorted(some) == ["gif", "webp"] and all(p.is_file() for p in some.values())
    assert len(list((tmp_path / "some" / "frames").glob("*.png"))) == 3
    assert not (tmp_path / "some" / "animation.mp4").exists()
    every = run(tmp_path / "every", kinds=("gif", "mp4", "webp"))
    assert sorted(every) == ["gif", "mp4", "webp"] and all(p.stat().st_size > 0 for p in every.values())
    assert raster_writers(cfg, None, tmp_path / "none", ("gif",)) == {}


@pytest.mark.skipif(not sys.platform.startswith("linux") or (os.cpu_count() or 1) < 2,
                    reason="the helper forks, on Linux with two cores or more")
def test_a_run_folder_written_beside_the_helper_is_the_same(tmp_path, monkeypatch) -> None:
    """With the helper drawing half the frames and writing the PNG frames, GIF and WebP, the run
    folder is the one written alone; a helper lost before the writers leaves it the same too."""
    import torch

    from flexiclip.helper_process import ENV, HelperProcess
    from flexiclip.runs.write import write_run_folder
    from tests._support.runs import assert_same_run_files

    monkeypatch.delenv(ENV, raising=False)
    clipart, mesh, vertices = scene(tmp_path, True)
    cfg = SimpleNamespace(size=SIZE, fps=10, render=RenderConfig(size=SIZE), export_supersample=2, background="")
    v32 = torch.as_tensor(vertices, dtype=torch.float32)
    keypoints = np.repeat(clipart.rig.keypoints[None], len(TURNS), axis=0)
    alone = write_run_folder(cfg, clipart, mesh, v32, keypoints, tmp_path / "alone")
    helper, lost = HelperProcess.fork(), HelperProcess.fork()
    assert helper is not None and lost is not None
    lost.close()
    try:
        beside = write_run_folder(cfg, clipart, mesh, v32, keypoints, tmp_path / "beside", helper=helper)
        write_run_folder(cfg, clipart, mesh, v32, keypoints, tmp_path / "lost", helper=lost)
    finally:
        helper.close()
    names = assert_same_run_files(tmp_path / "alone", tmp_path / "beside")
    assert assert_same_run_files(tmp_path / "alone", tmp_path / "lost") == names
    assert {"animation.gif", "animation.webp", "animation.mp4", "contact_sheet.png",
            "frames/frame_004.png"} <= set(names)
    assert beside.gif.name == alone.gif.name and beside.webp is not None and beside.contact_sheet.is_file()
