"""The Bézier trajectory MLP (spatial posing parameters, paper Sec. 3.2).

As in AniClipart, the control points are not free parameters but the output of
a small MLP whose (constant) input is the normalised initial control points of
all keypoints, flattened. Sharing one network across keypoints couples their
motion, which is what makes the parameterisation smoother than free control
points. The paper: "For spatial posing, cubic Bézier control points, we use a
4-layer MLP with LeakyReLU activation, with the final layer being linear".
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn

from flexiclip.errors import FlexiClipError
from flexiclip.motion.bezier import frame_times, sample_bezier
from flexiclip.motion.bezier_spline import free_point_count, sample_bezier_spline, spline_control_points
from flexiclip.motion.clip_time import frame_params

__all__ = ["TrajectoryConfig", "BezierTrajectoryMLP"]


@dataclass
class TrajectoryConfig:
    """Configuration of :class:`BezierTrajectoryMLP`.

    Attributes
    ----------
    hidden : int
        Hidden layer width (default 128).
    num_layers : int
        Number of linear layers, the last one linear (no activation); the paper
        uses 4 (default). Must be at least 2.
    negative_slope : float
        Slope of LeakyReLU for negative inputs (default 0.01, PyTorch's).
    output_scale : float | None
        Canvas pixels per unit of network output. ``None`` (default) means
        ``size / 2``: the network then works in normalised canvas units, where
        the canvas spans ``[-1, 1]``, on input and output alike.
    init_scale : float
        Factor applied to PyTorch's default initialisation of the last layer's
        weight and bias (default 0.05). Small but not zero: the first video is
        the rest pose plus a motion of about a pixel at 256 px, and every
        parameter receives a gradient from the first step.
    looping : bool
        Play each curve forward then backward (see
        :func:`flexiclip.motion.bezier.frame_times`); default ``False``. With
        ``segments ≥ 2`` the spline instead runs once over the clip and closes
        C¹ on the rest pose (:mod:`flexiclip.motion.bezier_spline`).
    segments : int | None
        ``K`` cubic segments per keypoint over equal spans of clip time, joined
        C¹ (:mod:`flexiclip.motion.bezier_spline`). ``1`` is the paper's single
        cubic and reproduces it bit for bit. ``None`` (default) means automatic:
        1, except for keyframes / motion guidance, where the run derives ``K``
        from the key poses (see ``flexiclip.train.components``).
    """

    hidden: int = 128
    num_layers: int = 4
    negative_slope: float = 0.01
    output_scale: float | None = None
    init_scale: float = 0.05
    looping: bool = False
    segments: int | None = None


class BezierTrajectoryMLP(nn.Module):
    """Cubic Bézier control points of every keypoint from a small MLP.

    Parameters
    ----------
    keypoints : Tensor
        ``(M, 2)`` rest keypoints in canvas pixels; ``c_0(i) = keypoints[i]``
        is fixed (a buffer), the network predicts offsets of ``c_1 … c_3``.
    size : int
        Canvas size in pixels (square canvas), used to normalise the input.
    config : TrajectoryConfig
        Network shape and initialisation.
    segments : int | None
        Spline segments ``K``; ``None`` takes ``config.segments`` (``None`` there means 1).

    Notes
    -----
    Input ``x = flatten(2 c_init / size − 1)`` with ``c_init`` the rest
    trajectory (all four control points on the keypoint), shape ``(8 M,)``;
    output ``(2 F M,)`` offsets of the ``F`` free control points
    (:func:`~flexiclip.motion.bezier_spline.free_point_count`; ``F = 3`` for one
    segment) reshaped to ``(M, F, 2)`` and multiplied by the output scale. The module's dtype
    and device are those of ``keypoints`` (move it with ``.to()`` like any module).
    """

    # buffers (registered in __init__)
    keypoints: Tensor
    net_input: Tensor
    pin_projector: Tensor | None
    pin_offset: Tensor | None

    def __init__(self, keypoints: Tensor, size: int, config: TrajectoryConfig,
                 segments: int | None = None) -> None:
        super().__init__()
        segments = segments if segments is not None else (config.segments or 1)
        self.segments = int(segments)
        self.num_free = free_point_count(self.segments, config.looping)
        if keypoints.ndim != 2 or keypoints.shape[1] != 2 or keypoints.shape[0] < 1:
            raise FlexiClipError(
                f"keypoints must have shape (M, 2) with M >= 1, got {tuple(keypoints.shape)}"
            )
        if size <= 0:
            raise FlexiClipError(f"canvas size must be positive, got {size}")
        if config.num_layers < 2:
            raise FlexiClipError(f"trajectory MLP needs at least 2 layers, got {config.num_layers}")
        self.config = config
        self.size = int(size)
        scale = config.output_scale if config.output_scale is not None else size / 2
        self.output_scale = float(scale)
        keypoints = keypoints.detach().clone()
        num_keypoints = keypoints.shape[0]
        self.register_buffer("keypoints", keypoints)
        initial = keypoints[:, None, :].expand(num_keypoints, 4, 2)
        self.register_buffer("net_input", (2.0 * initial / size - 1.0).reshape(-1).clone())
        # key-pose pins (see pin): offsets = pin_projector @ raw offsets + pin_offset; none by default
        self.register_buffer("pin_projector", None, persistent=False)
        self.register_buffer("pin_offset", None, persistent=False)

        dims = [8 * num_keypoints] + [config.hidden] * (config.num_layers - 1) + [2 * self.num_free * num_keypoints]
        layers: list[nn.Module] = []
        for i in range(config.num_layers):
            last = nn.Linear(dims[i], dims[i + 1], dtype=keypoints.dtype, device=keypoints.device)
            layers.append(last)
            if i < config.num_layers - 1:
                layers.append(nn.LeakyReLU(config.negative_slope))
        self.net = nn.Sequential(*layers)
        with torch.no_grad():
            last.weight.mul_(config.init_scale)
            last.bias.mul_(config.init_scale)

    @property
    def num_keypoints(self) -> int:
        """Number of keypoints ``M``."""
        return int(self.keypoints.shape[0])

    def raw_offsets(self) -> Tensor:
        """The network's offsets before any pin, ``(M, F, 2)`` canvas pixels."""
        raw: Tensor = self.net(self.net_input)
        return raw.view(self.num_keypoints, self.num_free, 2) * self.output_scale

    def offsets(self) -> Tensor:
        """Offsets of the free control points from the keypoint, ``(M, F, 2)`` canvas pixels.

        Without pins the network's output; with pins (:meth:`pin`) its projection
        onto the curves through the pinned poses.
        """
        raw = self.raw_offsets()
        if self.pin_projector is None or self.pin_offset is None:  # (pin sets both)
            return raw
        return torch.einsum("gf,mfc->mgc", self.pin_projector, raw) + self.pin_offset

    @property
    def pinned(self) -> bool:
        """Whether key poses are pinned (:meth:`pin`)."""
        return self.pin_projector is not None

    @torch.no_grad()
    def pin(self, frames: Tensor, poses: Tensor, num_frames: int) -> bool:
        """Make the curves pass exactly through poses at some frames, whatever the network says.

        The frame samples are linear in the free offsets, ``A_k x = p_k − p_0`` (rows
        ``frames`` of :meth:`sampling_matrix`), so the curves through the poses form an
        affine subspace; :meth:`offsets` becomes the orthogonal projection of the
        network's offsets onto it, ``x ↦ (I − A_k⁺ A_k) x + A_k⁺ (p_k − p_0)``, a fixed
        linear map that gradients flow through. Pins that would leave no freedom
        (``rank A_k = F``: more key frames than one curve can pass through freely,
        e.g. a single cubic) are refused and nothing changes.

        Parameters
        ----------
        frames : Tensor
            ``(P,)`` int frame indices in ``[0, N)``.
        poses : Tensor
            ``(P, M, 2)`` keypoints at those frames, canvas px.
        num_frames : int
            ``N``, the clip length the frames refer to.

        Returns
        -------
        bool
            Whether the pins were applied.
        """
        m = self.num_keypoints
        if poses.shape != (frames.shape[0], m, 2):
            raise FlexiClipError(f"pinned poses must be ({frames.shape[0]}, {m}, 2), got {tuple(poses.shape)}")
        a = self.sampling_matrix(num_frames).double()[frames.long()]  # (P, F)
        if a.shape[0] == 0 or int(torch.linalg.matrix_rank(a.cpu())) >= self.num_free:
            return False
        a_plus = torch.linalg.pinv(a.cpu()).to(a.device)  # (F, P)
        eye = torch.eye(self.num_free, dtype=torch.float64, device=a.device)
        rhs = poses.double() - self.keypoints.double()[None]  # (P, M, 2)
        dtype = self.keypoints.dtype
        self.pin_projector = (eye - a_plus @ a).to(dtype)
        self.pin_offset = torch.einsum("fp,pmc->mfc", a_plus, rhs).to(dtype)
        return True

    def forward(self) -> Tensor:
        """Control points of every keypoint's curve.

        Returns
        -------
        Tensor
            ``(M, 3K + 1, 2)`` canvas pixels (``(M, 4, 2)`` for one segment);
            ``[:, 0]`` is exactly ``keypoints``.
        """
        return self._control_points(self.keypoints, self.offsets())

    def _control_points(self, start: Tensor, offsets: Tensor) -> Tensor:
        """``(B, 2)`` first points and ``(B, F, 2)`` free offsets → ``(B, 3K + 1, 2)``."""
        kp = start[:, None, :]
        if self.segments == 1:
            return torch.cat((kp, kp + offsets), dim=1)
        control = spline_control_points(offsets, self.segments, self.config.looping)
        return torch.cat((kp, kp + control[:, 1:]), dim=1)

    def _sample(self, control: Tensor, num_frames: int) -> Tensor:
        """``(B, 3K + 1, 2)`` control points → ``(N, B, 2)`` positions at the frame times."""
        if self.segments == 1:
            u = frame_times(num_frames, self.config.looping, dtype=control.dtype, device=control.device)
            return sample_bezier(control, u)
        u = torch.as_tensor(frame_params(num_frames, self.config.looping), dtype=control.dtype, device=control.device)
        return sample_bezier_spline(control, u)

    def keypoint_trajectories(self, num_frames: int) -> Tensor:
        """Keypoint positions of every frame.

        Parameters
        ----------
        num_frames : int
            ``N`` frames, curve parameters from :func:`frame_times` with this
            module's ``config.looping`` (one segment) or
            :func:`~flexiclip.motion.clip_time.frame_params` (a spline of several
            segments: ``u_t = t / N`` when looping, where it closes by itself, else
            ``t / (N − 1)``).

        Returns
        -------
        Tensor
            ``(N, M, 2)`` canvas pixels; frame 0 equals ``keypoints`` exactly
            (when looping, frame ``N`` — not written — would too).
        """
        return self._sample(self(), num_frames)

    def sampling_matrix(self, num_frames: int) -> Tensor:
        """The linear map from one keypoint's free offsets to its motion.

        Returns
        -------
        Tensor
            ``(N, F)``: ``keypoint_trajectories(N)[:, i] − keypoints[i] = A @ offsets()[i]``
            (the same ``A`` for both coordinates and every keypoint).
        """
        eye = torch.eye(self.num_free, dtype=self.keypoints.dtype, device=self.keypoints.device)
        probes = torch.stack((eye, torch.zeros_like(eye)), dim=-1)  # (F, F, 2): probe j moves point j in x
        start = torch.zeros(self.num_free, 2, dtype=eye.dtype, device=eye.device)
        return self._sample(self._control_points(start, probes), num_frames)[..., 0]

    @torch.no_grad()
    def fit_to(self, targets: Tensor, weights: Tensor | None = None) -> Tensor:
        """Start the curves at the least-squares fit of target keypoints.

        Solves ``min_x Σ_t w_t ‖A_t x_i − (q_t(i) − p_0(i))‖²`` for every keypoint
        (``A`` from :meth:`sampling_matrix`) and shifts the last layer's bias so
        that :meth:`offsets` returns the fit exactly; the weights of the network
        are untouched, so every parameter still gets its gradient. Frame 0 stays
        the rest pose whatever the targets say there. With pins (:meth:`pin`) the
        fit is taken among the curves through the pinned poses.

        Parameters
        ----------
        targets : Tensor
            ``(N, M, 2)`` keypoints of every frame, canvas px.
        weights : Tensor | None
            ``(N,)`` non-negative frame weights (``None``: all 1; a negative weight counts as 0).

        Returns
        -------
        Tensor
            ``(N, M, 2)`` the fitted trajectories.
        """
        n, m = targets.shape[0], self.num_keypoints
        if targets.shape != (n, m, 2) or n < 1:
            raise FlexiClipError(f"targets must be (N, {m}, 2), got {tuple(targets.shape)}")
        a = self.sampling_matrix(n).double()  # (N, F)
        rhs = (targets.double() - self.keypoints.double()[None]).reshape(n, 2 * m)  # (N, 2M)
        projector, offset = self.pin_projector, self.pin_offset
        if projector is not None and offset is not None:  # pinned: fit within the pinned curves, x = P y + c
            rhs = rhs - a @ offset.double().transpose(0, 1).reshape(self.num_free, 2 * m)
            a = a @ projector.double()
        w = torch.ones(n, dtype=torch.float64, device=a.device) if weights is None else weights.double()
        root = w.clamp_min(0).sqrt()[:, None]
        # rcond: the pinned directions are zero only to float32 precision, keep them out of the fit
        fit = torch.linalg.lstsq((root * a).cpu(), (root * rhs).cpu(), rcond=1e-6, driver="gelsd").solution
        fit = fit.to(a.device).reshape(self.num_free, m, 2).transpose(0, 1)  # (M, F, 2)
        last = self.net[-1]
        assert isinstance(last, nn.Linear)  # the output layer (for the type checker)
        raw = self.net(self.net_input).view(m, self.num_free, 2)
        shift = fit.to(raw.dtype) / self.output_scale - raw
        last.bias.add_(shift.reshape(-1))
        return self.keypoint_trajectories(n)
