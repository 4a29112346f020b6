"""Dense frames of :class:`~flexiclip.render.cell_frames.CellFrames`, to compare with the renderer's."""

from __future__ import annotations

from torch import Tensor

from flexiclip.render.cell_frames import CellFrames


def scatter_to_frames(frames: CellFrames, background: Tensor) -> tuple[Tensor, Tensor]:
    """The dense ``(N, 3, H, W)`` RGB over ``background`` ``(3,)`` and ``(N, 1, H, W)`` alpha of ``frames``.

    Not differentiable.
    """
    n, _, height, width = frames.shape
    rgb = background.to(frames.rgb.dtype).view(3, 1).expand(3, n * height * width).clone()
    rgb[:, frames.cells] = frames.rgb.detach()
    alpha = frames.rgb.new_zeros(1, n * height * width)
    alpha[:, frames.cells] = frames.alpha.detach()
    return (rgb.view(3, n, height, width).transpose(0, 1).contiguous(),
            alpha.view(1, n, height, width).transpose(0, 1).contiguous())
