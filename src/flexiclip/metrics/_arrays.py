"""Input conversion and shape checks shared by the metric functions.

The metric functions accept NumPy arrays, anything ``np.asarray`` understands
(nested lists) and torch tensors (detached and moved to the CPU here, without
importing torch). They raise :class:`ValueError` with a message naming the
argument and the expected shape.
"""

from __future__ import annotations

from typing import Any

import numpy as np

ArrayLike = Any
"""NumPy array, nested sequence or ``torch.Tensor``."""


def to_numpy(x: ArrayLike) -> np.ndarray:
    """Return ``x`` as a NumPy array (torch tensors are detached, moved to CPU).

    Parameters
    ----------
    x : array-like or torch.Tensor
        Any shape.

    Returns
    -------
    np.ndarray
        Same shape and (for tensors) the NumPy equivalent of the dtype.
    """
    if hasattr(x, "detach") and hasattr(x, "cpu"):
        x = x.detach().cpu()
        if str(getattr(x, "dtype", "")) == "torch.bfloat16":
            x = x.float()
        return np.asarray(x.numpy())
    return np.asarray(x)


def as_points(x: ArrayLike, name: str, ndim: int, shape_text: str) -> np.ndarray:
    """Float64 array of 2-D points with ``ndim`` axes, the last of length 2.

    Parameters
    ----------
    x : array-like
        Points; the last axis holds ``(x, y)`` canvas pixels.
    name : str
        Argument name used in error messages.
    ndim : int
        Required number of axes (3 for ``(N, M, 2)``, 2 for ``(V, 2)``).
    shape_text : str
        Human-readable expected shape, e.g. ``"(N, M, 2)"``.

    Returns
    -------
    np.ndarray
        ``float64`` array of the same shape.

    Raises
    ------
    ValueError
        On a wrong number of axes, a last axis other than 2, an empty axis or
        non-finite values.
    """
    arr = to_numpy(x)
    if arr.ndim != ndim or arr.shape[-1] != 2:
        raise ValueError(f"{name} must have shape {shape_text}, got {arr.shape}")
    if arr.size == 0 or 0 in arr.shape:
        raise ValueError(f"{name} must not be empty, got shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.complexfloating):
        raise ValueError(f"{name} must be real numbers, got dtype {arr.dtype}")
    arr = arr.astype(np.float64, copy=False)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr


def require_frames(arr: np.ndarray, count: int, metric: str) -> np.ndarray:
    """``arr`` itself if its first (frame) axis has at least ``count`` entries.

    Raises
    ------
    ValueError
        ``"{metric} needs at least {count} frames, got N"`` otherwise.
    """
    if arr.shape[0] < count:
        raise ValueError(f"{metric} needs at least {count} frames, got {arr.shape[0]}")
    return arr


def frames_to_255(frames: ArrayLike, name: str = "frames") -> np.ndarray:
    """Frames as ``float64`` on the 0–255 intensity scale.

    Parameters
    ----------
    frames : array-like or torch.Tensor
        ``(N, H, W, 3)``; ``uint8`` (0–255) or floating point in ``[0, 1]``.
    name : str
        Argument name used in error messages.

    Returns
    -------
    np.ndarray
        ``(N, H, W, 3)`` float64 in ``[0, 255]``.

    Raises
    ------
    ValueError
        On a wrong shape, another dtype, or float values outside ``[0, 1]``.
    """
    arr = to_numpy(frames)
    if arr.ndim != 4 or arr.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (N, H, W, 3), got {arr.shape}")
    if 0 in arr.shape:
        raise ValueError(f"{name} must not be empty, got shape {arr.shape}")
    if arr.dtype == np.uint8:
        return arr.astype(np.float64)
    if np.issubdtype(arr.dtype, np.floating):
        arr = arr.astype(np.float64)
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} contains NaN or infinite values")
        lo, hi = float(arr.min()), float(arr.max())
        if lo < -1e-6 or hi > 1.0 + 1e-6:
            raise ValueError(
                f"float {name} must be in [0, 1], got values in [{lo:.4g}, {hi:.4g}]"
                " (pass uint8 for 0-255 images)"
            )
        return np.clip(arr, 0.0, 1.0) * 255.0
    raise ValueError(f"{name} must be uint8 or float in [0, 1], got dtype {arr.dtype}")


def frames_to_uint8(frames: ArrayLike, name: str = "frames") -> np.ndarray:
    """Frames as ``uint8`` RGB, rounding float input in ``[0, 1]``.

    Parameters
    ----------
    frames : array-like or torch.Tensor
        ``(N, H, W, 3)`` uint8 or float in ``[0, 1]``.
    name : str
        Argument name used in error messages.

    Returns
    -------
    np.ndarray
        ``(N, H, W, 3)`` uint8.
    """
    arr = to_numpy(frames)
    if arr.dtype == np.uint8 and arr.ndim == 4 and arr.shape[-1] == 3 and 0 not in arr.shape:
        return arr
    return np.rint(frames_to_255(arr, name)).astype(np.uint8)
