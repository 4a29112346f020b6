"""Analytic guidance: a Gaussian prior around a target video (tests, benchmarks, offline runs).

The prior is ``p(X) ∝ exp(−‖X − X_ref‖² / 2σ²)`` over videos ``X`` (``N×3×H×W``), so

* ``score(X) = −(X − X_ref) / σ²`` exactly, and the "SDS" loss is its negative
  log-density ``L_sds = 0.5 ‖X − X_ref‖² / σ² / norm`` with ``∂L_sds/∂X = −score / norm``
  (``norm = X.numel()`` for ``reduction="mean"``, ``1`` for ``"sum"``);
* noised with std ``s`` (``X_t' = X + s ε``) the smoothed density is Gaussian with
  variance ``σ² + s²`` and score ``−(X_t' − X_ref)/(σ² + s²)``. At the SAME draw
  ``(s, ε)`` for the video and the reference ``X_{J^P}`` the noise cancels in the
  difference. The flow score term compares noise predictions, as the diffusion
  prior's does (``ε̂ = −s·score``, the units of ``ε̂_J − ε̂_{J^P}`` in video SDS):
  ``L_flow_score = ‖ε̂(X_J) − sg(ε̂(X_{J^P}))‖² / norm
  = s² ‖X_J − X_{J^P}‖² / (σ² + s²)² / norm`` (no Jacobian to omit here). Its
  weight ``s²/(σ²+s²)²`` is at most ``1/(4σ²)``, the scale of the SDS term; in raw
  score units it would reach ``1/σ⁴`` at small ``s`` and swamp the SDS term.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

from flexiclip.errors import InputError
from flexiclip.guidance.base import GuidanceOutput, NoiseDraw, Reduction, check_reference, rng_device
from flexiclip.guidance.cell_pyramid import cell_pyramid_sums
from flexiclip.guidance.pyramid_sums import pyramid_sums
from flexiclip.render.cell_frames import CellFrames

_VIDEO_SUFFIXES = {".gif", ".mp4", ".webm", ".mov", ".avi", ".mkv", ".apng", ".webp", ".png"}
_PILLOW_SUFFIXES = {".gif", ".apng", ".webp", ".png"}


@dataclass
class TargetConfig:
    """Configuration of :class:`TargetGuidance`.

    Attributes
    ----------
    sigma:
        Standard deviation of the Gaussian prior around the target (pixel units, [0,1]).
    noise_min, noise_max:
        Range of the noise std ``s`` of a draw (uniform), used by the flow score.
    reduction:
        ``"mean"`` (losses divided by the number of pixel values) or ``"sum"``.
    pyramid:
        The SDS term is a Gaussian prior on a pyramid of the video: one level per
        entry, downsampled by that factor at a 256-px canvas (scaled with the
        video size; 1 = the frames themselves) and smoothed, averaged over levels.
        Coarse levels give a gradient when a limb is far from where the target
        has it (plain pixel error has none once the shapes no longer overlap), so
        large motions are recovered; the finest level keeps the detail. The flow
        score stays on the frames themselves.
    """

    sigma: float = 0.1
    noise_min: float = 0.02
    noise_max: float = 0.5
    reduction: Reduction = "mean"
    pyramid: tuple[int, ...] = (1, 4, 16)


class TargetGuidance:
    """Gaussian prior around ``target`` implementing the ``Guidance`` protocol.

    Parameters
    ----------
    target:
        ``(N, 3, H, W)`` target video ``X_ref`` in ``[0, 1]`` (moved to the rendered
        video's device and dtype at each call).
    config:
        :class:`TargetConfig` (defaults if ``None``).
    """

    def __init__(self, target: Tensor, config: TargetConfig | None = None) -> None:
        if target.ndim != 4 or target.shape[1] != 3:
            raise InputError(f"target video must have shape (frames, 3, H, W), got {tuple(target.shape)}")
        self.config = config or TargetConfig()
        if self.config.sigma <= 0:
            raise ValueError(f"sigma must be > 0, got {self.config.sigma}")
        if not 0.0 <= self.config.noise_min <= self.config.noise_max:
            raise ValueError(f"need 0 <= noise_min <= noise_max, got {self.config.noise_min}, {self.config.noise_max}")
        self.target = target.detach()
        self._channel_major: Tensor | None = None  # (3, N H W): the target at every cell, for on_cells

    def _target_like(self, video: Tensor) -> Tensor:
        """The target on ``video``'s device/dtype; a shape mismatch is a user error."""
        self._check_shape(tuple(video.shape))
        return self.target.to(device=video.device, dtype=video.dtype)

    def _check_shape(self, shape: tuple[int, ...]) -> None:
        """Raise :class:`InputError` unless the animation's video ``shape`` is the target's."""
        if shape != tuple(self.target.shape):
            raise InputError(f"target video is {tuple(self.target.shape)} (frames, 3, H, W) but the animation "
                             f"renders {shape}; load the target with the same --frames and --size")

    def draw_noise(self, video: Tensor, generator: torch.Generator | None = None) -> NoiseDraw:
        """Draw ``s ~ U(noise_min, noise_max)`` (stored as ``timestep``) and ``ε`` ``(N,3,H,W)``.

        ``weight`` is 1: the analytic score needs no weighting.
        """
        std = self._noise_level(generator)
        device = rng_device(generator)
        noise = torch.randn(tuple(video.shape), generator=generator, device=device)
        draw = NoiseDraw(timestep=std, noise=noise, weight=torch.ones((), device=device))
        return draw.to(video.device)

    def _noise_level(self, generator: torch.Generator | None) -> Tensor:
        """``s ~ U(noise_min, noise_max)``, a ``()`` tensor on the generator's device."""
        unit = torch.rand((), generator=generator, device=rng_device(generator))
        return self.config.noise_min + (self.config.noise_max - self.config.noise_min) * unit

    def score(self, video: Tensor, draw: NoiseDraw) -> Tensor:
        """``−(X + s ε − X_ref) / (σ² + s²)`` ``(N,3,H,W)``, differentiable w.r.t. ``video``."""
        target = self._target_like(video)
        std = draw.timestep.to(video)
        noisy = video + std * draw.noise.to(video)
        return -(noisy - target) / (self.config.sigma**2 + std**2)

    def __call__(self, video: Tensor, reference: Tensor | None = None, draw: NoiseDraw | None = None,
                 generator: torch.Generator | None = None) -> GuidanceOutput:
        """Losses ``{"sds"[, "flow_score"]}`` of ``video`` ``(N,3,H,W)`` in ``[0,1]``.

        ``draw`` is only used for the flow score (drawn from ``generator`` when a
        reference is given and ``draw`` is ``None``).
        """
        target = self._target_like(video)
        if reference is not None:
            check_reference(video, reference)
        factors = self._factors(video.shape[-1])
        # every squared norm in one autograd node (pyramid_sums): the levels of X − X_ref, ‖X − X_{J^P}‖²
        sums, flow_sum = pyramid_sums(video, target, factors, reference)
        mse = None if 1 in factors else float((video - target).detach().square().mean())
        return self._output(sums, flow_sum, factors, video.numel(), reference is not None, draw, generator, mse)

    def off_background(self, background: Tensor) -> Tensor:
        """``(K,)`` int64 cells (:mod:`~flexiclip.render.cell_frames`) where the target is not ``background``.

        ``background`` is ``(3,)`` RGB. (The trainer asks once: its components are fixed.)
        """
        bg = background.to(self.target).view(1, 3, 1, 1)
        differs = (self.target != bg).any(dim=1)  # (N, H, W)
        return torch.nonzero(differs.flatten()).squeeze(1)

    def on_cells(self, frames: CellFrames, reference: CellFrames | None = None, draw: NoiseDraw | None = None,
                 generator: torch.Generator | None = None) -> GuidanceOutput:
        """:meth:`__call__` of the dense video of ``frames`` (and ``reference``), computed on the cells.

        ``frames.cells`` must include :meth:`off_background` of the render's background
        (:meth:`~flexiclip.render.mesh_renderer.MeshRenderer.render_pair_cells` with it as
        ``keep``): then the losses and their gradients are those of the dense frames.
        """
        self._check_shape(frames.shape)
        dtype, device = frames.rgb.dtype, frames.rgb.device
        if self._channel_major is None or self._channel_major.dtype != dtype or self._channel_major.device != device:
            self._channel_major = self.target.to(device=device, dtype=dtype).transpose(0, 1).reshape(3, -1)
        factors = self._factors(frames.shape[-1])
        sums, flow_sum = cell_pyramid_sums(frames, self._channel_major, factors, reference)
        numel = frames.shape[0] * 3 * frames.shape[2] * frames.shape[3]
        mse = None
        if 1 not in factors:  # the log's mean squared error, which no level holds then
            target = self._channel_major.index_select(1, frames.cells)
            mse = float((frames.rgb - target).detach().square().sum()) / numel
        return self._output(sums, flow_sum, factors, numel, reference is not None, draw, generator, mse)

    def _factors(self, width: int) -> list[int]:
        """The pyramid's factors at a video ``width`` px wide (given at 256 px, scaled)."""
        scale = width / 256.0
        return [max(1, round(f * scale)) for f in (tuple(self.config.pyramid) or (1,))]

    def _output(self, sums: Tensor, flow_sum: Tensor, factors: list[int], numel: int, flow: bool,
                draw: NoiseDraw | None, generator: torch.Generator | None, mse: float | None) -> GuidanceOutput:
        """The losses and logs from the squared norms of :func:`pyramid_sums` of a ``numel``-value video."""
        norm = float(numel) if self.config.reduction == "mean" else 1.0
        sigma2 = self.config.sigma**2
        sds = 0.5 * sums.sum() / len(factors) / sigma2 / norm
        losses = {"sds": sds}
        if mse is None:  # the frames' mean squared error: level 1's sum
            mse = float(sums[factors.index(1)].detach()) / numel
        logs = {"sds": float(sds.detach()), "target_mse": mse}
        if flow:
            if draw is None:  # ε cancels in the difference below: only the level s is drawn
                std = self._noise_level(generator).to(sums)
            else:
                std = draw.timestep.to(sums)
            # s·(score(X_J) − score(X_{J^P})) at one draw = −s (X_J − X_{J^P}) / (σ² + s²)
            score = std.square() * flow_sum / (sigma2 + std**2) ** 2 / norm
            losses["flow_score"] = score
            logs.update({"t": float(std), "w": 1.0, "flow_score": float(score.detach())})
        return GuidanceOutput(losses=losses, logs=logs)


# ---------------------------------------------------------------------- loading
def _natural_key(path: Path) -> list[object]:
    """Sort key putting ``frame_2`` before ``frame_10``."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", path.name)]


def _read_frames(path: Path) -> list[np.ndarray]:
    """Frames of a video file or PNG folder as ``(H, W, C)`` uint8/float arrays."""
    import imageio.v3 as iio

    if path.is_dir():
        files = sorted((p for p in path.iterdir() if p.suffix.lower() == ".png"), key=_natural_key)
        if not files:
            raise InputError(f"target folder {path} holds no PNG frames; give frame_000.png, frame_001.png, ...")
        try:
            return [np.asarray(iio.imread(p, plugin="pillow", mode="RGBA")) for p in files]
        except Exception as error:  # imageio raises many types for broken files
            raise InputError(f"cannot read a PNG frame in {path} ({type(error).__name__}); check the files") from error
    if path.suffix.lower() not in _VIDEO_SUFFIXES:
        raise InputError(f"target {path} is not a video; give a GIF/MP4 file or a folder of PNG frames")
    try:
        if path.suffix.lower() in _PILLOW_SUFFIXES:
            array = np.asarray(iio.imread(path, index=None, plugin="pillow", mode="RGBA"))
        else:
            array = np.asarray(iio.imread(path, index=None))
    except Exception as error:  # imageio raises OSError, ValueError, RuntimeError, ...
        raise InputError(f"cannot read target video {path} ({type(error).__name__}); "
                         "give a GIF/MP4 file or a PNG folder") from error
    if array.ndim == 3:  # one still image
        array = array[None]
    if array.ndim != 4 or array.shape[0] == 0:
        raise InputError(f"target {path} holds no video frames")
    return list(array)


def _to_rgb(frame: np.ndarray) -> Tensor:
    """``(H, W, C)`` array → ``(3, H, W)`` float in [0,1], alpha composited on white."""
    data = torch.from_numpy(np.ascontiguousarray(frame))
    data = data.float() / 255.0 if frame.dtype == np.uint8 else data.float().clamp(0, 1)
    if data.ndim == 2:
        data = data[..., None]
    channels = data.shape[-1]
    if channels in (2, 4):  # gray+alpha, RGBA
        alpha = data[..., -1:]
        data = data[..., :-1] * alpha + (1.0 - alpha)
    if data.shape[-1] == 1:
        data = data.expand(*data.shape[:-1], 3)
    return data[..., :3].permute(2, 0, 1).contiguous()


def _square(frame: Tensor, size: int) -> Tensor:
    """Letterbox ``(3, H, W)`` onto a white square and resample to ``(3, size, size)``."""
    _, height, width = frame.shape
    side = max(height, width)
    canvas = torch.ones(3, side, side, dtype=frame.dtype)
    top, left = (side - height) // 2, (side - width) // 2
    canvas[:, top : top + height, left : left + width] = frame
    if side == size:
        return canvas
    resized = F.interpolate(canvas[None], size=(size, size), mode="bilinear", align_corners=False,
                            antialias=side > size)
    return resized[0].clamp(0.0, 1.0)


def load_target_video(path: Path, size: int, num_frames: int) -> Tensor:
    """Read a target video for :class:`TargetGuidance`.

    Parameters
    ----------
    path:
        A GIF / MP4 (any format imageio reads) or a folder of PNG frames (natural
        sort order of the file names).
    size:
        Output side in pixels; frames are letterboxed on white to a square, then
        resampled (bilinear, antialiased when shrinking).
    num_frames:
        Number of output frames; frame ``i`` takes the source frame nearest to time
        ``i / (num_frames − 1)`` of the clip (ties go to the later frame).

    Returns
    -------
    Tensor
        ``(num_frames, 3, size, size)`` float32 in ``[0, 1]`` (alpha composited on white).

    Raises
    ------
    InputError
        The path is missing, not a video, unreadable, or an empty folder.
    """
    path = Path(path).expanduser()
    if size < 1 or num_frames < 1:
        raise InputError(f"target size and frame count must be positive, got size={size}, frames={num_frames}")
    if not path.exists():
        raise InputError(f"target video {path} not found; give a GIF/MP4 file or a folder of PNG frames")
    frames = _read_frames(path)
    count = len(frames)
    if num_frames == 1:
        indices = [0]
    else:
        indices = [int(np.floor(i * (count - 1) / (num_frames - 1) + 0.5)) for i in range(num_frames)]
    cache: dict[int, Tensor] = {}
    out = []
    for index in indices:
        if index not in cache:
            cache[index] = _square(_to_rgb(frames[index]), size)
        out.append(cache[index])
    return torch.stack(out)
