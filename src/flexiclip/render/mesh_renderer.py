"""Differentiable rendering of a textured, layered triangle mesh.

Each frame's deformed mesh is scan-converted at ``size * supersample`` sample
pixels without gradients (:mod:`flexiclip.render.rasterize`). Every covered
sample maps through its face's affine map (deformed → rest, differentiable in
the vertices) to a rest position, where the face's layer texture is read
bilinearly with ``grid_sample`` (:mod:`flexiclip.render.texture_atlas`). Samples of multiply
covered pixels are composited front to back (:mod:`flexiclip.render.overlap`).
Samples are averaged into output pixels (box anti-aliasing) and composited over
the background.

Gradients reach the vertices through the texture lookups: because the mesh is
dilated beyond the drawing, the drawing's edges lie inside faces and move with
the rest positions, so no visibility gradient is needed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import Tensor, nn

from flexiclip.render.cell_frames import CellFrames, cell_slots, sample_cells, sample_slots
from flexiclip.render.composite import channel_base, channel_rows, composite_over
from flexiclip.render.face_affine import face_affine
from flexiclip.render.render_config import RenderConfig
from flexiclip.render.overlap import TURN_BIN, order_overlapping, transmittance
from flexiclip.render.rasterize import canonical_edge_corners, overlapping_samples, rasterize_triangles
from flexiclip.render.span_shading import shade_spans
from flexiclip.render.texture_atlas import build_atlas, rest_to_grid, sample_atlas, visible_faces

if TYPE_CHECKING:  # pragma: no cover
    from flexiclip.clipart.clipart import Clipart
    from flexiclip.mesh.mesh import Mesh

@dataclass
class RenderOutput:
    """Rendered frames.

    Attributes
    ----------
    rgb : Tensor
        ``(N, 3, H, W)`` in [0, 1], composited over the background.
    alpha : Tensor
        ``(N, 1, H, W)`` coverage in [0, 1].
    """

    rgb: Tensor
    alpha: Tensor


class MeshRenderer(nn.Module):
    """Renders deformed copies of a textured rest mesh, differentiably in the vertices.

    Parameters
    ----------
    faces : Tensor
        ``(F, 3)`` int64 vertex indices.
    rest_vertices : Tensor
        ``(V, 2)`` rest positions in canvas pixels.
    face_layer : Tensor
        ``(F,)`` int64 layer of each face; higher layers are drawn on top.
    textures : Tensor
        ``(L, 4, Ht, Wt)`` premultiplied RGBA in [0, 1], one per layer, covering
        the canvas.
    config : RenderConfig, optional
        Output size, supersampling, background.
    canvas_size : int, optional
        Canvas side in the vertices' units (default ``config.size``); the
        output is scaled by ``config.size / canvas_size``.
    """

    # buffers (registered in __init__)
    atlas: Tensor
    faces: Tensor
    face_layer: Tensor
    rest_origin: Tensor
    rest_edges: Tensor
    edge_p: Tensor
    edge_q: Tensor
    background: Tensor

    def __init__(
        self,
        faces: Tensor,
        rest_vertices: Tensor,
        face_layer: Tensor,
        textures: Tensor,
        config: RenderConfig | None = None,
        canvas_size: int | None = None,
    ) -> None:
        super().__init__()
        self.config = config or RenderConfig()
        cfg = self.config
        cfg.validate()
        faces = torch.as_tensor(faces, dtype=torch.int64)
        rest = torch.as_tensor(rest_vertices, dtype=torch.float32)
        face_layer = torch.as_tensor(face_layer, dtype=torch.int64)
        textures = torch.as_tensor(textures, dtype=torch.float32)
        if faces.ndim != 2 or faces.shape[1] != 3 or rest.ndim != 2 or rest.shape[1] != 2:
            raise ValueError(
                f"faces must be (F, 3) and rest_vertices (V, 2), got {tuple(faces.shape)}, {tuple(rest.shape)}"
            )
        if textures.ndim != 4 or textures.shape[1] != 4:
            raise ValueError(f"textures must be (L, 4, H, W), got {tuple(textures.shape)}")
        if face_layer.shape != faces.shape[:1] or (faces.numel() and int(face_layer.max()) >= textures.shape[0]):
            raise ValueError("face_layer must be (F,) with values below the number of textures")
        self.canvas_size = int(canvas_size or cfg.size)
        self.size, self.supersample = int(cfg.size), int(cfg.supersample)
        self.num_vertices = int(rest.shape[0])
        self.samples_per_unit = self.size * self.supersample / self.canvas_size
        textures = self._prefilter(textures)
        self.num_layers, _, self.layer_height, self.layer_width = (int(d) for d in textures.shape)
        self.register_buffer("atlas", build_atlas(textures), persistent=False)

        keep = visible_faces(faces, rest, face_layer, textures[:, 3], self.canvas_size)
        keep = torch.nonzero(keep).squeeze(1)
        faces, face_layer = faces.index_select(0, keep), face_layer.index_select(0, keep)
        a, b, c = (rest[faces[:, k]] for k in range(3))
        edge_p, edge_q = canonical_edge_corners(faces)
        self.register_buffer("faces", faces, persistent=False)
        self.register_buffer("face_layer", face_layer, persistent=False)
        self.register_buffer("rest_origin", a, persistent=False)  # (Fa, 2)
        self.register_buffer("rest_edges", torch.stack([b - a, c - a], dim=-1), persistent=False)  # (Fa, 2, 2)
        self.register_buffer("edge_p", edge_p, persistent=False)
        self.register_buffer("edge_q", edge_q, persistent=False)
        bg = torch.tensor([float(c) for c in cfg.background], dtype=torch.float32)
        self.register_buffer("background", bg, persistent=False)

    # ------------------------------------------------------------------ setup
    def _prefilter(self, textures: Tensor) -> Tensor:
        """Box-filter ``(L, 4, Ht, Wt)`` textures to the sample resolution if an integer multiple."""
        n = round(self.canvas_size * self.samples_per_unit)
        h, w = textures.shape[-2:]
        if self.config.prefilter and h == w and h % n == 0 and h // n > 1:
            return nn.functional.avg_pool2d(textures, h // n)
        return textures

    @classmethod
    def from_clipart(cls, clipart: Clipart, mesh: Mesh, config: RenderConfig | None = None) -> MeshRenderer:
        """Renderer for ``clipart``'s layer textures on ``mesh`` (rest = ``mesh.vertices``)."""
        textures = torch.from_numpy(np.ascontiguousarray(clipart.textures, dtype=np.float32)).permute(0, 3, 1, 2)
        return cls(
            torch.from_numpy(np.asarray(mesh.faces, dtype=np.int64)),
            torch.from_numpy(np.asarray(mesh.vertices, dtype=np.float32)),
            torch.from_numpy(np.asarray(mesh.face_layer, dtype=np.int64)),
            textures,
            config,
            canvas_size=clipart.size,
        )

    @property
    def num_active_faces(self) -> int:
        """Faces kept after dropping those that can only read transparent texels."""
        return int(self.faces.shape[0])

    # ---------------------------------------------------------------- forward
    def forward(self, vertices: Tensor) -> RenderOutput:
        """Render frames.

        Parameters
        ----------
        vertices : Tensor
            ``(N, V, 2)`` (or ``(V, 2)`` for one frame) deformed vertex positions
            in canvas pixels, on the renderer's device; float32 or float64.

        Returns
        -------
        RenderOutput
            ``rgb`` ``(N, 3, H, W)`` and ``alpha`` ``(N, 1, H, W)``, in the dtype of
            ``vertices``, differentiable in ``vertices``.
        """
        if vertices.ndim == 2:
            vertices = vertices[None]
        if vertices.ndim != 3 or vertices.shape[1:] != (self.num_vertices, 2):
            raise ValueError(f"vertices must be (N, {self.num_vertices}, 2), got {tuple(vertices.shape)}")
        chunk = self.config.chunk_frames or vertices.shape[0]
        parts = [self._render(vertices[i : i + chunk])[0] for i in range(0, vertices.shape[0], chunk)]
        return self._composite(parts)

    def render_pair(self, vertices: Tensor, reference: Tensor) -> tuple[RenderOutput, RenderOutput]:
        """Render ``(N, V, 2)`` ``vertices`` (differentiably) and ``reference`` (no graph), one rasterisation.

        The pixels of each face are scan-converted once, from ``vertices``; the reference
        reads the texture through its own faces' affine maps at those pixels. For two
        close meshes (the flow loss's ``X_J`` and ``X_{J^P}``) this is the reference
        render up to pixels along edges that changed face, which read the neighbour's
        map extended by a fraction of a pixel. Returns both :class:`RenderOutput`.
        """
        if vertices.ndim == 2:
            vertices, reference = vertices[None], reference[None]
        if vertices.ndim != 3 or vertices.shape[1:] != (self.num_vertices, 2) or reference.shape != vertices.shape:
            raise ValueError(f"vertices and reference must both be (N, {self.num_vertices}, 2), "
                             f"got {tuple(vertices.shape)} and {tuple(reference.shape)}")
        chunk = self.config.chunk_frames or vertices.shape[0]
        parts = [self._render(vertices[i : i + chunk], reference[i : i + chunk].detach())
                 for i in range(0, vertices.shape[0], chunk)]
        main = self._composite([p[0] for p in parts])
        refs = [p[1] for p in parts]
        with torch.no_grad():
            ref = self._composite([r for r in refs if r is not None])
        return main, ref

    def render_pair_cells(self, vertices: Tensor, reference: Tensor | None,
                          keep: Tensor) -> tuple[CellFrames, CellFrames | None]:
        """:meth:`render_pair` (or :meth:`forward` without ``reference``) at the cells only.

        The same values as the dense frames at the cells the samples touch and at
        ``keep`` (``(K,)`` int64 cells); every other pixel of the dense frames is the
        background. ``chunk_frames`` is ignored (one pass). Returns :class:`CellFrames`
        of ``vertices`` (differentiable) and of ``reference`` (no graph) or ``None``.
        """
        if vertices.ndim != 3 or vertices.shape[1:] != (self.num_vertices, 2):
            raise ValueError(f"vertices must be (N, {self.num_vertices}, 2), got {tuple(vertices.shape)}")
        n = vertices.shape[0]
        if self.num_active_faces == 0:
            raise ValueError("render_pair_cells needs a mesh with visible faces; use render_pair")
        main, ref, cells = self._render(vertices, None if reference is None else reference.detach(), keep)
        assert cells is not None  # (keep was given)
        shape = (n, 3, self.size, self.size)
        rgb, alpha = composite_over(main.view(1, 4, 1, -1), self.background)
        out = CellFrames(cells, rgb.view(3, -1), alpha.view(1, -1), shape)
        if ref is None:
            return out, None
        with torch.no_grad():
            rgb_ref, alpha_ref = composite_over(ref.view(1, 4, 1, -1), self.background)
        return out, CellFrames(cells, rgb_ref.view(3, -1), alpha_ref.view(1, -1), shape)

    def _composite(self, parts: list[Tensor]) -> RenderOutput:
        """Premultiplied ``(n, 4, H, W)`` chunks → :class:`RenderOutput` over the background."""
        prem = parts[0] if len(parts) == 1 else torch.cat(parts, dim=0)
        rgb, alpha = composite_over(prem, self.background)
        return RenderOutput(rgb=rgb, alpha=alpha)

    def _affine(self, corners: Tensor) -> Tensor:
        """``(6, T)`` maps deformed → rest for ``(n, Fa, 3, 2)`` deformed corners (:func:`face_affine`)."""
        return face_affine(corners, self.rest_edges, self.rest_origin)

    def _render(self, vertices: Tensor, reference: Tensor | None = None,
                keep: Tensor | None = None) -> tuple[Tensor, Tensor | None, Tensor | None]:
        """``(n, 4, H, W)`` premultiplied RGBA of ``(n, V, 2)`` vertices (and of ``reference``).

        ``reference`` (``(n, V, 2)``, no gradient) is rendered on the coverage of
        ``vertices`` (see :meth:`render_pair`); ``None`` renders ``vertices`` only. With
        ``keep`` (``(K,)`` cells, :mod:`~flexiclip.render.cell_frames`), both are ``(4, P)``
        at the cells the samples touch and ``keep``, and the third result holds those ``(P,)``
        cells (``None`` without ``keep``).
        """
        n, dtype = vertices.shape[0], vertices.dtype
        H = W = self.size  # size and supersample are fixed at construction (the textures depend on them)
        ss = self.supersample
        Hs = Ws = H * ss
        cells = n * H * W
        Fa = self.num_active_faces
        if Fa == 0:
            empty = vertices.new_zeros(n, 4, H, W)
            return empty + 0.0 * vertices.sum(), None if reference is None else empty, None
        atlas = self.atlas if self.atlas.dtype == dtype else self.atlas.to(dtype)
        k = self.samples_per_unit

        corners = self._corners(vertices)
        rest_affine, grid_affine = self._maps(corners)  # (6, n Fa): canvas -> rest canvas, -> atlas grid
        cov = rasterize_triangles(
            (corners.detach() * k).flatten(0, 1), self.edge_p.repeat(n, 1), self.edge_q.repeat(n, 1), Hs, Ws
        )
        line = torch.div(cov.span_tri, Fa, rounding_mode="floor") * Hs + cov.span_row
        span, col = cov.sample_span, cov.col
        target = sample_cells(cov, Fa, H, W, ss)
        multi = overlapping_samples(cov, line)
        # one scatter into the flat (n, 4, H, W) buffer (channel c of a cell at base + c · stride),
        # or the (4, P) buffer of the touched cells (keep given); samples of multiply covered
        # pixels are left out of it (base −1) and composited separately
        shape: tuple[int, ...]
        if keep is None:
            length, shape, stride = 4 * cells, (n, 4, H, W), H * W

            def to_base(cell: Tensor) -> Tensor:
                return channel_base(cell, H * W)
        else:
            kept_cells, position = cell_slots(target, keep, cells)
            length, shape, stride = 4 * kept_cells.numel(), (4, kept_cells.numel()), kept_cells.numel()

            def to_base(cell: Tensor) -> Tensor:
                return sample_slots(cell, position)

        def to_flat(cell: Tensor) -> Tensor:
            return channel_rows(to_base(cell), stride)

        base = to_base(target)
        if multi.numel():
            m_span, m_col, m_target = (t.index_select(0, multi) for t in (span, col, target))
            base.index_fill_(0, multi, -1)

        def shade(rest: Tensor, grid: Tensor) -> Tensor:
            out = shade_spans(grid, cov, base, stride, atlas, k, ss, length)
            if multi.numel():
                kept, contrib = self._composite_overlaps(
                    cov.span_tri.index_select(0, m_span), cov.span_row.index_select(0, m_span), m_col, m_target,
                    line.index_select(0, m_span) * Ws + m_col, rest, grid, atlas)
                out.index_add_(0, to_flat(kept).flatten(), contrib.flatten())
            return out.view(shape)

        main = shade(rest_affine, grid_affine)
        kept = None if keep is None else kept_cells
        if reference is None:
            return main, None, kept
        with torch.no_grad():
            ref = shade(*self._maps(self._corners(reference.to(dtype))))
        return main, ref, kept

    def _corners(self, vertices: Tensor) -> Tensor:
        """``(n, Fa, 3, 2)`` corners of the active faces; a non-finite face's corners are zeroed."""
        n, Fa = vertices.shape[0], self.num_active_faces
        corners = vertices.index_select(1, self.faces.flatten()).view(n, Fa, 3, 2)
        if not bool(torch.isfinite(vertices).all()):  # (checked on the vertices: a third of the corners)
            # a face with a NaN/inf corner covers nothing and passes no gradient
            finite = torch.isfinite(corners).flatten(2).all(dim=2)
            corners = torch.where(finite[..., None, None], corners, torch.zeros_like(corners))
        return corners

    def _maps(self, corners: Tensor) -> tuple[Tensor, Tensor]:
        """``(6, n Fa)`` deformed canvas → rest canvas and → atlas grid maps of ``corners``."""
        n = corners.shape[0]
        rest_affine = self._affine(corners)
        grid_affine = rest_to_grid(
            rest_affine, self.face_layer.repeat(n), self.layer_height, self.atlas.shape[2], self.canvas_size
        )
        return rest_affine, grid_affine

    def _composite_overlaps(
        self,
        tri: Tensor,
        row: Tensor,
        col: Tensor,
        target: Tensor,
        pixel: Tensor,
        rest_affine: Tensor,
        grid_affine: Tensor,
        atlas: Tensor,
    ) -> tuple[Tensor, Tensor]:
        """Front-to-back composite of the samples of multiply covered pixels, to scatter.

        ``tri, row, col`` ``(K,)``: each sample's triangle (frame-major face index), sample
        row and column; ``target`` its output cell (``frame · H W + pixel``); ``pixel`` its
        sample pixel's id (equal: same pixel); ``rest_affine, grid_affine`` the ``(6, T)``
        canvas → rest and → atlas grid maps; ``atlas`` ``(1, 4, Ha, Wt)``. Returns the
        ``(K',)`` output cells and the ``(4, K')`` premultiplied RGBA contributions of the
        ``K'`` kept samples.
        """
        Fa = self.num_active_faces
        k = self.samples_per_unit
        face = tri - torch.div(tri, Fa, rounding_mode="floor") * Fa
        x = (col.to(atlas.dtype) + 0.5) / k
        y = (row.to(atlas.dtype) + 0.5) / k
        with torch.no_grad():
            a = rest_affine.detach().index_select(1, tri)
            u, v = a[0] * x + a[1] * y + a[2], a[3] * x + a[4] * y + a[5]
            # within a layer the more turned face is in front (a raised arm over the head it
            # crosses, not a patchwork of both); equal turns fall back to the face index
            turn = torch.atan2(a[3] - a[1], a[0] + a[4]).abs()
            bins = torch.floor(turn / TURN_BIN).to(torch.int64)
            priority = bins * Fa + face
            keep, depth = order_overlapping(pixel, self.face_layer.index_select(0, face), priority, u, v)
        tri, x, y, target = (t.index_select(0, keep) for t in (tri, x, y, target))
        g = grid_affine.index_select(1, tri)
        vals = sample_atlas(atlas, g[0] * x + g[1] * y + g[2], g[3] * x + g[4] * y + g[5])
        ss = self.supersample
        contrib = vals * (transmittance(vals[3], depth) / (ss * ss))
        return target, contrib

