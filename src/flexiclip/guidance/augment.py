"""AniClipart-style augmentation of a rendered video before the diffusion prior.

AniClipart feeds the video SDS a randomly perspective-warped (distortion 0.5, white
fill) and randomly resized-cropped (scale 0.7–1.0) copy of the frames, with ONE set of
parameters for all frames so the augmentation adds no motion. This module does the same
without torchvision: both transforms are composed into one 3×3 homography mapping
output pixels to input pixels, sampled with a single ``grid_sample`` (bilinear), so the
result is differentiable w.r.t. the video. Out-of-frame pixels are white.

To augment the video ``X_J`` and its reference ``X_{J^P}`` identically (the flow score
needs it), draw the parameters once with :func:`sample_augment_params` and pass them to
:func:`augment_video` for both.

Coordinates are continuous pixels (``x`` right, ``y`` down, pixel ``(i, j)`` covers
``[j, j+1] × [i, i+1]``), the convention of ``grid_sample(align_corners=False)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor


@dataclass
class AugmentConfig:
    """Configuration of :func:`augment_video`.

    Attributes
    ----------
    enabled:
        ``False`` returns the video unchanged.
    perspective:
        Distortion scale of the random perspective (torchvision's ``distortion_scale``):
        each corner moves inwards by up to ``perspective/2`` of the side. ``0`` disables.
    perspective_p:
        Probability of applying the perspective warp.
    crop_scale:
        Range of the crop area as a fraction of the frame (random resized crop).
    crop_ratio:
        Range of the crop aspect ratio ``w / h`` (log-uniform).
    fill:
        Value of pixels outside the source frame (1.0 = white).
    """

    enabled: bool = True
    perspective: float = 0.5
    perspective_p: float = 1.0
    crop_scale: tuple[float, float] = (0.7, 1.0)
    crop_ratio: tuple[float, float] = (3.0 / 4.0, 4.0 / 3.0)
    fill: float = 1.0


@dataclass
class AugmentParams:
    """One augmentation draw, shared by all frames (and by the reference video).

    Attributes
    ----------
    matrix:
        ``(3, 3)`` float64 homography mapping output pixel coordinates ``(x, y, 1)`` to
        source pixel coordinates (perspective ∘ crop).
    height, width:
        Frame size the matrix was drawn for.
    """

    matrix: Tensor
    height: int
    width: int


def _uniform(generator: torch.Generator | None, low: float, high: float) -> float:
    """One uniform float in ``[low, high]`` from ``generator`` (CPU or its device)."""
    device = generator.device if generator is not None else torch.device("cpu")
    return low + (high - low) * float(torch.rand((), generator=generator, device=device, dtype=torch.float64))


def homography_from_points(source: Tensor, destination: Tensor) -> Tensor:
    """``(3, 3)`` matrix ``H`` with ``H · source[k] ∝ destination[k]`` for 4 point pairs.

    Parameters
    ----------
    source, destination:
        ``(4, 2)`` point coordinates (no three collinear).
    """
    rows = []
    rhs = []
    for (x, y), (u, v) in zip(source.tolist(), destination.tolist()):
        rows.append([x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y])
        rows.append([0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y])
        rhs.extend([u, v])
    a = torch.tensor(rows, dtype=torch.float64)
    b = torch.tensor(rhs, dtype=torch.float64)
    h = torch.linalg.solve(a, b)
    return torch.cat([h, torch.ones(1, dtype=torch.float64)]).reshape(3, 3)


def _perspective_matrix(height: int, width: int, generator: torch.Generator | None, config: AugmentConfig) -> Tensor:
    """Output → source homography of a random perspective (identity when not applied)."""
    distortion = config.perspective
    if distortion <= 0 or _uniform(generator, 0.0, 1.0) >= config.perspective_p:
        return torch.eye(3, dtype=torch.float64)
    dx, dy = distortion * width / 2.0, distortion * height / 2.0
    corners = torch.tensor([[0.0, 0.0], [width, 0.0], [width, height], [0.0, height]], dtype=torch.float64)
    moved = torch.tensor(
        [
            [_uniform(generator, 0, dx), _uniform(generator, 0, dy)],
            [width - _uniform(generator, 0, dx), _uniform(generator, 0, dy)],
            [width - _uniform(generator, 0, dx), height - _uniform(generator, 0, dy)],
            [_uniform(generator, 0, dx), height - _uniform(generator, 0, dy)],
        ],
        dtype=torch.float64,
    )
    # The content at the image corners moves to ``moved``: sample source at H(output).
    return homography_from_points(moved, corners)


def _crop_matrix(height: int, width: int, generator: torch.Generator | None, config: AugmentConfig) -> Tensor:
    """Output → crop-region affine map of a random resized crop (torchvision's sampling)."""
    area = float(height * width)
    log_low, log_high = math.log(config.crop_ratio[0]), math.log(config.crop_ratio[1])
    crop_w, crop_h, top, left = float(width), float(height), 0.0, 0.0
    for _ in range(10):
        target = area * _uniform(generator, *config.crop_scale)
        ratio = math.exp(_uniform(generator, log_low, log_high))
        w, h = math.sqrt(target * ratio), math.sqrt(target / ratio)
        if 0 < w <= width and 0 < h <= height:
            crop_w, crop_h = w, h
            top = _uniform(generator, 0.0, height - h)
            left = _uniform(generator, 0.0, width - w)
            break
    return torch.tensor(
        [[crop_w / width, 0.0, left], [0.0, crop_h / height, top], [0.0, 0.0, 1.0]], dtype=torch.float64
    )


def sample_augment_params(
    height: int, width: int, generator: torch.Generator | None = None, config: AugmentConfig | None = None
) -> AugmentParams:
    """Draw one perspective + resized-crop augmentation for ``height × width`` frames.

    Draws the perspective first, then the crop, from ``generator`` (global RNG if ``None``).
    """
    config = config or AugmentConfig()
    perspective = _perspective_matrix(height, width, generator, config)
    crop = _crop_matrix(height, width, generator, config)
    return AugmentParams(matrix=perspective @ crop, height=height, width=width)


def apply_augment(video: Tensor, params: AugmentParams, fill: float = 1.0) -> Tensor:
    """Warp every frame of ``video`` ``(N, C, H, W)`` with ``params`` (differentiable).

    Returns
    -------
    Tensor
        ``(N, C, H, W)``: ``video`` sampled bilinearly at ``params.matrix · (x, y, 1)``;
        ``fill`` outside the source frame.
    """
    n, _, height, width = video.shape
    if (height, width) != (params.height, params.width):
        raise ValueError(f"augmentation drawn for {params.height}x{params.width}, video is {height}x{width}")
    ys = torch.arange(height, dtype=torch.float64) + 0.5
    xs = torch.arange(width, dtype=torch.float64) + 0.5
    grid_y, grid_x = torch.meshgrid(ys, xs, indexing="ij")
    points = torch.stack([grid_x, grid_y, torch.ones_like(grid_x)], dim=-1)  # (H, W, 3)
    mapped = points @ params.matrix.T
    source = mapped[..., :2] / mapped[..., 2:3]
    normalised = torch.stack([source[..., 0] / width * 2.0 - 1.0, source[..., 1] / height * 2.0 - 1.0], dim=-1)
    grid = normalised.to(device=video.device, dtype=video.dtype).expand(n, height, width, 2)
    warped = F.grid_sample(video - fill, grid, mode="bilinear", padding_mode="zeros", align_corners=False)
    return warped + fill


def augment_video(
    video: Tensor,
    generator: torch.Generator | None = None,
    config: AugmentConfig | None = None,
    params: AugmentParams | None = None,
) -> Tensor:
    """Random perspective + resized crop, the same for all frames of ``video`` ``(N,3,H,W)``.

    Parameters
    ----------
    video:
        Frames in ``[0, 1]``.
    generator:
        RNG for the draw (ignored when ``params`` is given).
    config:
        :class:`AugmentConfig` (defaults if ``None``); ``enabled=False`` → identity.
    params:
        A draw from :func:`sample_augment_params` to reuse (e.g. for the reference).

    Returns
    -------
    Tensor
        ``(N, 3, H, W)`` augmented frames (the input itself when disabled).
    """
    config = config or AugmentConfig()
    if not config.enabled:
        return video
    if params is None:
        params = sample_augment_params(video.shape[-2], video.shape[-1], generator, config)
    return apply_augment(video, params, fill=config.fill)
