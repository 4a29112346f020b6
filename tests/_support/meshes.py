"""Small meshes built by hand for the tests, and mesh-quality checks."""

from __future__ import annotations

import numpy as np


def triangle_angles(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(F, 3)`` interior angles in degrees of each triangle (for mesh-quality checks)."""
    t = vertices[faces]
    out = []
    for i in range(3):
        u, w = t[:, (i + 1) % 3] - t[:, i], t[:, (i + 2) % 3] - t[:, i]
        cos = (u * w).sum(1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1))
        out.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    return np.stack(out, 1)
