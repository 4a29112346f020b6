"""Metrics of a finished animation: MV, TC, GD, DS, AE, CLIP identity, X-CLIP alignment.

Animation metrics (NumPy, also accept torch tensors):

=========  ==========================================  =========  ===========
name       definition                                  unit       better
=========  ==========================================  =========  ===========
DS         mean step ‖d_t − d_{t−1}‖, d_t = p_t − p_0  px/frame   lower
AE         mean ‖p_t − p_0‖² over all frames           px²        higher
MV         mean RMS distance to the mean position      px         higher
TC         mean |X_t − X_{t−1}| of consecutive frames  0–255      lower
GD         mean |ℓ_t/ℓ_0 − 1| of triangle edges × 100  %          lower
CLIP       mean cos(CLIP(X_t), CLIP(clipart))          cosine     higher
XCLIP      cos(X-CLIP video, X-CLIP text)              cosine     higher
=========  ==========================================  =========  ===========

The bitmap metrics (``ClipIdentity``, ``XClipAlignment``, ``tiny_clip``,
``tiny_xclip``) import ``transformers`` only when first used.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from flexiclip.metrics.animation_energy import animation_energy
from flexiclip.metrics.deformation_smoothness import deformation_smoothness
from flexiclip.metrics.geometric_deviation import geometric_deviation
from flexiclip.metrics.motion_vibrancy import motion_vibrancy
from flexiclip.metrics.run_metrics import compute_run_metrics, write_metrics_json
from flexiclip.metrics.temporal_consistency import temporal_consistency

_LAZY = {
    "ClipIdentity": "flexiclip.metrics.clip_identity",
    "XClipAlignment": "flexiclip.metrics.xclip_alignment",
    "tiny_clip": "flexiclip.metrics.tiny_models",
    "tiny_xclip": "flexiclip.metrics.tiny_models",
}

__all__ = [
    "ClipIdentity",
    "XClipAlignment",
    "animation_energy",
    "compute_run_metrics",
    "deformation_smoothness",
    "geometric_deviation",
    "motion_vibrancy",
    "temporal_consistency",
    "tiny_clip",
    "tiny_xclip",
    "write_metrics_json",
]


def __getattr__(name: str) -> Any:
    """Import the ``transformers``-backed names on first access."""
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
