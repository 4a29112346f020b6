"""Differentiable mesh renderer: exactness at rest, shifts, gradients, overlap rules."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from flexiclip.svg.resvg_render import render_svg_string
from flexiclip.render.mesh_renderer import MeshRenderer
from flexiclip.render.render_config import RenderConfig
from flexiclip.render.rasterize import canonical_edge_corners, overlapping_samples, rasterize_triangles

from tests._support.cliparts import BUNDLED, CLIPARTS, ClipartCase
from tests._support.meshes import ccw_triangulation

MAE_LIMIT = 1.5 / 255


def rect_mesh(x0: float, y0: float, x1: float, y1: float, area: float) -> tuple[np.ndarray, np.ndarray]:
    """Quality triangulation of a rectangle: ``(V, 2)`` vertices, ``(F, 3)`` CCW faces."""
    box = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)
    return ccw_triangulation(box, None, f"qa{area}")


def grid_mesh(x0: float, y0: float, step: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Regular ``n × n``-cell grid, each cell cut along its diagonal."""
    ii, jj = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="xy")
    v = np.stack([x0 + ii.ravel() * step, y0 + jj.ravel() * step], 1)
    idx = lambda i, j: j * (n + 1) + i  # noqa: E731
    faces = []
    for j in range(n):
        for i in range(n):
            faces += [[idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)], [idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)]]
    return v, np.array(faces, dtype=np.int64)


def make_renderer(v: np.ndarray, f: np.ndarray, textures: np.ndarray, layer: np.ndarray | None = None,
                  **cfg: object) -> MeshRenderer:
    """Renderer from numpy ``(V, 2)``, ``(F, 3)`` and ``(L, H, W, 4)`` textures."""
    tex = torch.from_numpy(np.ascontiguousarray(textures, dtype=np.float32)).permute(0, 3, 1, 2)
    layer = np.zeros(len(f), np.int64) if layer is None else layer
    return MeshRenderer(torch.from_numpy(f), torch.from_numpy(v).float(), torch.from_numpy(layer), tex,
                        RenderConfig(**cfg))  # type: ignore[arg-type]


def over_white(rgba: np.ndarray) -> np.ndarray:
    return rgba[..., :3] + (1.0 - rgba[..., 3:4])


def to_hwc(rgb: torch.Tensor) -> np.ndarray:
    return rgb.detach().permute(0, 2, 3, 1).cpu().double().numpy()


@pytest.fixture(scope="module")
def bat_svg() -> str:
    """A bundled drawing with thin parts and outlines (the bird; bat2 in earlier versions)."""
    return BUNDLED["bird"].svg.read_text()


@pytest.fixture(scope="module")
def bat_renderer(bat_svg: str) -> tuple[MeshRenderer, np.ndarray]:
    v, f = rect_mesh(-6, -6, 262, 262, 40)
    return make_renderer(v, f, render_svg_string(bat_svg, 1024, 1024)[None]), v


def blur(img: torch.Tensor, radius: int = 2) -> torch.Tensor:
    """Box blur of ``(N, C, H, W)`` images (zero padding), from shifted slices.

    (``avg_pool2d`` would do, but on a busy 2-core machine its thread start-up
    costs milliseconds per call, more than rendering these small images.)
    """
    k = 2 * radius + 1
    H, W = img.shape[-2:]
    p = torch.nn.functional.pad(img, (radius, radius, radius, radius))
    rows = sum(p[..., :, i : i + W] for i in range(k))
    return sum(rows[..., i : i + H, :] for i in range(k)) / (k * k)


def blob_texture(size: int, scale: int, centre: tuple[float, float], radius: float) -> np.ndarray:
    """Smooth, compactly supported coloured blob, ``(1, size*scale, size*scale, 4)`` premultiplied."""
    n = size * scale
    c = (np.arange(n) + 0.5) / scale
    x, y = np.meshgrid(c, c, indexing="xy")
    r2 = ((x - centre[0]) ** 2 + (y - centre[1]) ** 2) / radius**2
    a = np.clip(1.0 - r2, 0.0, None) ** 2
    rgb = np.stack([0.5 + 0.5 * np.sin(x / 3.0), 0.5 + 0.5 * np.cos(y / 4.0), 0.5 + 0.3 * np.sin((x + y) / 5.0)], -1)
    return (np.concatenate([rgb * a[..., None], a[..., None]], -1))[None].astype(np.float32)


def test_rasterizer_is_watertight_on_random_and_grid_aligned_meshes() -> None:
    v, f = rect_mesh(0, 0, 64, 64, 9)
    v = v + np.random.default_rng(0).uniform(-0.2, 0.2, v.shape)  # generic positions
    gv, gf = grid_mesh(0.5, 0.5, 7.0, 9)  # vertices and edges through pixel centres
    for verts, faces_np in ((v, f), (gv, gf)):
        faces = torch.from_numpy(faces_np)
        corners = torch.from_numpy(verts).float()[faces]
        p, q = canonical_edge_corners(faces)
        cov = rasterize_triangles(corners, p, q, 64, 64)
        pix = cov.span_row[cov.sample_span] * 64 + cov.col
        count = torch.bincount(pix, minlength=64 * 64).view(64, 64)
        lo, hi = (int(np.ceil(verts.min() - 0.5)), int(np.floor(verts.max() - 0.5)))
        assert int(count[lo : hi + 1, lo : hi + 1].min()) >= 1  # no holes
        multi = overlapping_samples(cov, cov.span_row)
        truth = torch.nonzero(count.flatten()[pix] > 1).squeeze(1)
        assert set(truth.tolist()) <= set(multi.tolist())  # every doubly covered sample is found
        if verts is v:
            assert int(count.max()) == 1  # generic positions: exactly one face per pixel centre


def test_shared_edges_are_not_composited_twice() -> None:
    # Vertices on sample-pixel centres: every diagonal and grid edge passes through centres.
    v, f = grid_mesh(0.25, 0.25, 2.0, 15)  # sample coordinates k + 0.5 at supersample 2
    tex = np.zeros((1, 64, 64, 4), np.float32)
    tex[...] = (0.25, 0.1, 0.4, 0.5)
    r = make_renderer(v, f, tex, size=32, supersample=2)
    out = r(torch.from_numpy(v).float())
    inner = out.alpha[0, 0, 1:30, 1:30]
    assert torch.allclose(inner, torch.full_like(inner, 0.5), atol=1e-6)
    rgb = out.rgb[0, :, 1:30, 1:30]
    assert torch.allclose(rgb[0], torch.full_like(rgb[0], 0.75), atol=1e-6)


def test_rest_render_matches_resvg(bat_svg: str, bat_renderer: tuple[MeshRenderer, np.ndarray]) -> None:
    r, v = bat_renderer
    ref = over_white(render_svg_string(bat_svg, 256, 256))
    img = to_hwc(r(torch.from_numpy(v).float()).rgb)[0]
    mae = np.abs(img - ref).mean()
    assert mae < MAE_LIMIT, f"rest MAE {mae * 255:.3f}/255"


@pytest.mark.parametrize("shift", [(3.0, -2.0), (0.5, 0.25), (1.37, -0.61)])
def test_translation_shifts_the_image(bat_svg: str, bat_renderer: tuple[MeshRenderer, np.ndarray],
                                      shift: tuple[float, float]) -> None:
    r, v = bat_renderer
    dx, dy = shift
    img = to_hwc(r(torch.from_numpy(v + np.array(shift)).float()).rgb)[0]
    moved = bat_svg.replace(">", f'><g transform="translate({dx} {dy})">', 1).replace("</svg>", "</g></svg>")
    ref = over_white(render_svg_string(moved, 256, 256))
    mae = np.abs(img - ref).mean()
    assert mae < MAE_LIMIT, f"shift {shift}: MAE {mae * 255:.3f}/255"
    if float(dx).is_integer() and float(dy).is_integer():
        rest = to_hwc(r(torch.from_numpy(v).float()).rgb)[0]
        rolled = np.roll(rest, (int(dy), int(dx)), axis=(0, 1))
        assert np.abs(img - rolled)[8:-8, 8:-8].max() < 1e-3  # integer shift is exact
    # Not just the rest image: the shift must be visible.
    assert np.abs(img - over_white(render_svg_string(bat_svg, 256, 256))).mean() > 3 * mae


@pytest.mark.parametrize("layers", [1, 2])
def test_gradient_matches_finite_differences(layers: int) -> None:
    torch.manual_seed(0)
    v, f = rect_mesh(1, 1, 31, 31, 14)
    tex = blob_texture(32, 4, (16.0, 15.0), 11.0)
    face_layer = None
    if layers == 2:  # a translucent second layer over the first: gradients through the compositing
        top = blob_texture(32, 4, (19.0, 18.0), 8.0)[..., [2, 0, 1, 3]] * 0.7
        tex = np.concatenate([tex, top])
        v, f = np.concatenate([v, v]), np.concatenate([f, f + len(v)])
        face_layer = np.repeat([0, 1], len(f) // 2)
    r = make_renderer(v, f, tex, face_layer, size=32, supersample=2).double()
    v0 = torch.from_numpy(v)
    target_v = v0 + torch.tensor([1.3, -0.8], dtype=torch.float64) + 0.4 * torch.randn_like(v0)
    with torch.no_grad():
        target = blur(r(target_v[None]).rgb)

    def loss(x: torch.Tensor) -> torch.Tensor:
        return ((blur(r(x[None]).rgb) - target) ** 2).mean()

    x = (v0 + 0.2 * torch.randn_like(v0)).requires_grad_()
    (grad,) = torch.autograd.grad(loss(x), x)
    h = 1e-4
    inner = np.flatnonzero(np.linalg.norm(v - 16.0, axis=1) < 11.0)  # vertices over the drawing
    fd = torch.zeros(len(inner), 2, dtype=torch.float64)
    with torch.no_grad():
        for n, i in enumerate(inner):
            for j in range(2):
                e = torch.zeros_like(v0)
                e[i, j] = h
                fd[n, j] = (loss(x + e) - loss(x - e)) / (2 * h)
    cos = torch.nn.functional.cosine_similarity(grad[inner].flatten(), fd.flatten(), dim=0)
    assert float(fd.norm()) > 0
    ratio = float(grad[inner].norm() / fd.norm())
    # both direction and size (measured: cosine 1 − 1e-16, norm ratio 1 − 4e-10)
    assert float(cos) > 0.999 and abs(ratio - 1.0) <= 0.02, f"cosine {float(cos):.4f}, norm ratio {ratio:.4f}"


def test_adam_recovers_a_translation() -> None:
    v, f = rect_mesh(1, 1, 31, 31, 14)
    r = make_renderer(v, f, blob_texture(32, 4, (16.0, 16.0), 9.0), size=32, supersample=2)
    v0 = torch.from_numpy(v).float()
    with torch.no_grad():
        target = r(v0[None] + torch.tensor([2.0, -1.5])).rgb
    x = v0.clone().requires_grad_()
    opt = torch.optim.Adam([x], lr=0.08)
    errors = []
    for _ in range(50):
        img = r(x[None]).rgb
        err = ((img - target) ** 2).mean()
        errors.append(float(err.detach()))
        loss = err + ((blur(img) - blur(target)) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        final = float(((r(x[None]).rgb - target) ** 2).mean())
    assert final < errors[0] / 30, f"error {errors[0]:.2e} -> {final:.2e}"


def two_squares(size: int, scale: int, a: tuple[int, int, int, int], b: tuple[int, int, int, int],
                same_layer: bool) -> np.ndarray:
    """Opaque red square ``a`` and blue square ``b`` (canvas px), in one or two textures."""
    n = size * scale
    tex = np.zeros((2, n, n, 4), np.float32)
    for k, (box, color) in enumerate(((a, (1, 0, 0)), (b, (0, 0, 1)))):
        x0, y0, x1, y1 = (c * scale for c in box)
        tex[k, y0:y1, x0:x1] = (*color, 1.0)
    return tex.max(axis=0, keepdims=True) if same_layer else tex


def pixel(out: torch.Tensor, x: int, y: int) -> tuple[float, ...]:
    return tuple(round(float(c), 3) for c in out[0, :, y, x])


def test_top_layer_wins_and_transparent_margins_do_not_punch_holes() -> None:
    tex = two_squares(32, 2, (4, 4, 20, 20), (12, 12, 28, 28), same_layer=False)
    v, f = rect_mesh(0, 0, 32, 32, 6)
    # Both layers cover the whole canvas; layer 1's faces come first in the face list.
    V = np.concatenate([v, v])
    F = np.concatenate([f + len(v), f])
    for red_layer in (0, 1):
        layer = np.concatenate([np.full(len(f), red_layer), np.full(len(f), 1 - red_layer)])
        textures = tex if red_layer == 0 else tex[::-1]
        out = make_renderer(V, F, textures, layer, size=32, supersample=2)(torch.from_numpy(V).float()).rgb
        top = (1.0, 0.0, 0.0) if red_layer == 1 else (0.0, 0.0, 1.0)
        assert pixel(out, 16, 16) == top  # overlap: top layer wins
        assert pixel(out, 8, 8) == (1.0, 0.0, 0.0)  # red seen through the blue layer's margin
        assert pixel(out, 24, 24) == (0.0, 0.0, 1.0)  # blue seen through the red layer's margin
        assert pixel(out, 28, 4) == (1.0, 1.0, 1.0)


def test_fold_within_a_layer_later_faces_on_top() -> None:
    tex = two_squares(32, 2, (4, 4, 12, 12), (20, 20, 28, 28), same_layer=True)
    va, fa = rect_mesh(0, 0, 16, 16, 4)
    vb, fb = rect_mesh(16, 16, 32, 32, 4)
    for blue_last in (True, False):
        if blue_last:
            V, F = np.concatenate([va, vb]), np.concatenate([fa, fb + len(va)])
            moved = np.r_[np.zeros(len(va)), np.ones(len(vb))].astype(bool)
        else:
            V, F = np.concatenate([vb, va]), np.concatenate([fb, fa + len(vb)])
            moved = np.r_[np.ones(len(vb)), np.zeros(len(va))].astype(bool)
        r = make_renderer(V, F, tex, size=32, supersample=2)
        D = V.copy()
        D[moved] -= 12.0  # blue square now at [8, 16]², overlapping the red one at [8, 12]²
        out = r(torch.from_numpy(D).float()).rgb
        assert pixel(out, 10, 10) == ((0.0, 0.0, 1.0) if blue_last else (1.0, 0.0, 0.0))
        assert pixel(out, 6, 6) == (1.0, 0.0, 0.0)  # inside the moved part's transparent margin
        assert pixel(out, 14, 14) == (0.0, 0.0, 1.0)


@pytest.mark.parametrize("direction", [1.0, -1.0], ids=["counter-clockwise", "clockwise"])
def test_within_a_layer_the_turned_part_is_in_front(direction: float) -> None:
    """A part turned 90° across another, either way round, is drawn whole in front, whatever the face order."""
    tex = two_squares(32, 2, (4, 4, 12, 12), (20, 20, 28, 28), same_layer=True)
    va, fa = rect_mesh(0, 0, 16, 16, 4)
    vb, fb = rect_mesh(16, 16, 32, 32, 4)
    for blue_first in (True, False):
        if blue_first:  # blue has the lower face indices: it used to lose every overlap
            V, F = np.concatenate([vb, va]), np.concatenate([fb, fa + len(vb)])
            moved = np.r_[np.ones(len(vb)), np.zeros(len(va))].astype(bool)
        else:
            V, F = np.concatenate([va, vb]), np.concatenate([fa, fb + len(va)])
            moved = np.r_[np.zeros(len(va)), np.ones(len(vb))].astype(bool)
        r = make_renderer(V, F, tex, size=32, supersample=2)
        D = V.copy()
        c = np.array([24.0, 24.0])
        rot = np.array([[0.0, -direction], [direction, 0.0]])
        D[moved] = (D[moved] - c) @ rot.T + c - 12.0  # blue turned ±90°, now at [8, 16]²
        out = r(torch.from_numpy(D).float()).rgb
        assert pixel(out, 10, 10) == (0.0, 0.0, 1.0), blue_first
        assert pixel(out, 6, 6) == (1.0, 0.0, 0.0)  # red through the turned part's margin


def test_batch_chunks_and_dtype_agree() -> None:
    v, f = rect_mesh(0, 0, 64, 64, 10)
    r = make_renderer(v, f, blob_texture(64, 2, (30.0, 33.0), 20.0), size=64, supersample=2)
    torch.manual_seed(1)
    v0 = torch.from_numpy(v).float()
    frames = v0[None] + torch.randn(3, 1, 2) * 3 + 0.6 * torch.randn(3, *v0.shape)  # with small folds
    batch = r(frames)
    single = torch.cat([r(fr).rgb for fr in frames])
    assert batch.rgb.shape == (3, 3, 64, 64) and batch.alpha.shape == (3, 1, 64, 64)
    assert torch.allclose(batch.rgb, single, atol=1e-6)
    r.config.chunk_frames = 2
    try:
        assert torch.allclose(r(frames).rgb, batch.rgb, atol=1e-6)
    finally:
        r.config.chunk_frames = 0
    out64 = r(frames.double())
    assert out64.rgb.dtype == torch.float64
    assert (out64.rgb.float() - batch.rgb).abs().max() < 1e-3
    assert float(batch.rgb.min()) >= 0.0 and float(batch.rgb.max()) <= 1.0


def test_bad_render_options_are_reported() -> None:
    from flexiclip.errors import FlexiClipError

    v, f = rect_mesh(0, 0, 16, 16, 20)
    tex = np.zeros((1, 32, 32, 4), np.float32)
    for bad in ({"supersample": 0}, {"size": 2.5}, {"background": (1.0, 1.0)}, {"chunk_frames": -1}):
        with pytest.raises(FlexiClipError, match="render"):
            make_renderer(v, f, tex, **{"size": 16, **bad})
    r = make_renderer(v, f, tex, size=16)
    with pytest.raises(ValueError, match="vertices must be"):
        r(torch.zeros(2, len(v) + 1, 2))


def test_non_finite_and_far_away_vertices_render_nothing_there() -> None:
    v, f = rect_mesh(1, 1, 31, 31, 14)
    r = make_renderer(v, f, blob_texture(32, 4, (16.0, 16.0), 9.0), size=32, supersample=2)
    x = torch.from_numpy(v).float()
    centre = int(np.argmin(np.linalg.norm(v - 16.0, axis=1)))
    for bad in (float("nan"), float("inf"), 1e12):
        y = x.clone()
        y[centre] = bad
        y = y.requires_grad_()
        out = r(y[None])
        assert torch.isfinite(out.rgb).all()
        out.rgb.mean().backward()
        assert torch.isfinite(y.grad[torch.arange(len(v)) != centre]).all()
        # the faces around the broken vertex are gone: the centre shows background
        assert float(out.alpha[0, 0, 16, 16].detach()) < float(r(x[None]).alpha[0, 0, 16, 16])


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_cuda_matches_cpu(bat_renderer: tuple[MeshRenderer, np.ndarray]) -> None:
    r, v = bat_renderer
    v0 = torch.from_numpy(v).float()[None] + torch.tensor([0.7, -1.2])
    cpu = r(v0).rgb
    rc = r.to("cuda")
    try:
        x = v0.cuda().requires_grad_()
        out = rc(x).rgb
        out.mean().backward()
        assert x.grad is not None and torch.isfinite(x.grad).all()
        assert (out.cpu() - cpu).abs().max() < 1e-4
    finally:
        r.to("cpu")


@pytest.mark.parametrize("case", CLIPARTS, ids=str)
def test_clipart_rest_render_matches_resvg(case: ClipartCase) -> None:
    load = pytest.importorskip("flexiclip.clipart.load").load
    build_mesh = pytest.importorskip("flexiclip.mesh.build_mesh").build_mesh
    clipart = load(case.svg, size=256, supersample=4)
    mesh = build_mesh(clipart)
    r = MeshRenderer.from_clipart(clipart, mesh, RenderConfig(size=256, supersample=2))
    img = to_hwc(r(torch.from_numpy(mesh.vertices).float()).rgb)[0]
    ref = over_white(render_svg_string(case.svg.read_text(), 256, 256))
    mae = float(np.abs(img - ref).mean())
    assert mae < MAE_LIMIT, f"{case.name}: rest MAE (x255) {mae * 255:.3f} over {MAE_LIMIT * 255:.1f}"


def test_render_pair_is_both_renders_and_shares_one_rasterisation() -> None:
    """``render_pair``: its first render is ``forward``'s (values and gradient); its reference
    is the reference's own render away from the face edges that moved, and has no graph."""
    v, f = rect_mesh(0, 0, 64, 64, 10)
    r = make_renderer(v, f, blob_texture(64, 2, (30.0, 33.0), 20.0), size=64, supersample=1)
    torch.manual_seed(2)
    v0 = torch.from_numpy(v).float()
    frames = (v0[None] + torch.randn(3, 1, 2) * 3 + 0.4 * torch.randn(3, *v0.shape)).requires_grad_()
    reference = frames.detach() + 0.05 * torch.randn(frames.shape)  # a small correction apart
    main, ref = r.render_pair(frames, reference)
    alone = r(frames)
    assert torch.allclose(main.rgb, alone.rgb, atol=1e-6) and not ref.rgb.requires_grad
    weights = torch.rand(main.rgb.shape)
    (g_pair,) = torch.autograd.grad((main.rgb * weights).sum(), frames)
    (g_alone,) = torch.autograd.grad((r(frames).rgb * weights).sum(), frames)
    assert torch.allclose(g_pair, g_alone, atol=1e-5)
    exact = r(reference).rgb
    difference = (ref.rgb - exact).abs()
    assert float(difference.mean()) < 2e-3 and float(difference.max()) < 0.1
    far = r.render_pair(frames, reference + 20.0)[1].rgb  # a different mesh is not the main render
    assert float((far - main.rgb.detach()).abs().mean()) > 10 * float(difference.mean())
    r.config.chunk_frames = 2
    try:
        chunked = r.render_pair(frames, reference)
        assert torch.allclose(chunked[0].rgb, main.rgb, atol=1e-6)
        assert torch.allclose(chunked[1].rgb, ref.rgb, atol=1e-6)
    finally:
        r.config.chunk_frames = 0


def test_overlap_detections_draw_the_same_frames(monkeypatch: pytest.MonkeyPatch) -> None:
    """The exact overlap count (C) and the torch code's superset give the same frames and gradients:
    a sample alone at its pixel keeps its full weight in the front-to-back composite."""
    import functools

    from flexiclip.render import mesh_renderer, rasterize

    tex = two_squares(32, 2, (4, 4, 12, 12), (20, 20, 28, 28), same_layer=True)
    va, fa = rect_mesh(0, 0, 16, 16, 4)
    vb, fb = rect_mesh(16, 16, 32, 32, 4)
    V, F = np.concatenate([va, vb]), np.concatenate([fa, fb + len(va)])
    D = V.copy()
    D[len(va):] -= 12.0  # the squares overlap
    renderer = make_renderer(V, F, tex, size=32, supersample=2)
    results = []
    for backend in ("torch", "auto"):
        monkeypatch.setattr(mesh_renderer, "overlapping_samples",
                            functools.partial(rasterize.overlapping_samples, backend=backend))
        vertices = torch.from_numpy(D).float().requires_grad_(True)
        out = renderer(vertices)
        (out.rgb * torch.linspace(0, 1, out.rgb.numel()).view_as(out.rgb)).sum().backward()
        results.append((out.rgb.detach(), vertices.grad))
    (a, ga), (b, gb) = results
    assert ga is not None and gb is not None and ga.abs().max() > 0
    torch.testing.assert_close(a, b, rtol=0, atol=1e-6)
    torch.testing.assert_close(ga, gb, rtol=1e-5, atol=1e-5)
