"""Shared fixtures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

REPO = Path(__file__).resolve().parents[1]
SHARED_CLIPARTS = REPO.parent / "shared" / "cliparts"
CLIPART_NAMES = ["bat2", "dolphin2", "man_dance", "man_jump", "man_rap", "woman_wave"]


@pytest.fixture(scope="session")
def shared_cliparts() -> Path:
    """Folder of AniClipart sample cliparts beside the checkout (skips if absent)."""
    if not SHARED_CLIPARTS.is_dir():
        pytest.skip(f"shared cliparts not found at {SHARED_CLIPARTS}")
    return SHARED_CLIPARTS


@pytest.fixture(scope="session", autouse=True)
def one_torch_thread():
    """Tests use tiny tensors: one torch thread is as fast, and immune to the 10-20x
    stalls two threads show on a 2-core machine whose other core is busy."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def triangle_angles(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(F, 3)`` interior angles in degrees of each triangle (for mesh-quality checks)."""
    t = vertices[faces]
    out = []
    for i in range(3):
        u, w = t[:, (i + 1) % 3] - t[:, i], t[:, (i + 2) % 3] - t[:, i]
        cos = (u * w).sum(1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1))
        out.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    return np.stack(out, 1)
