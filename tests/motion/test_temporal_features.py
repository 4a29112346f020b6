"""The temporal module's token features against NumPy float64 references, term by term."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from flexiclip.motion.temporal_features import face_context, face_context_dim, time_features


def _reference_context(rest: np.ndarray, faces: np.ndarray, size: float, frequencies: int) -> np.ndarray:
    """The docstring's features in NumPy float64: centroid, sin and cos (centroid-major), log area."""
    corners = rest[faces]  # (F, 3, 2)
    centroid = 2.0 * corners.mean(axis=1) / size - 1.0
    angles = math.pi * centroid[:, :, None] * np.arange(1, frequencies + 1)  # (F, 2, K)
    e1, e2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    columns = [centroid, np.sin(angles).reshape(len(faces), -1), np.cos(angles).reshape(len(faces), -1),
               np.log(area / area.mean())[:, None]]
    return np.concatenate(columns, axis=1)


def _mesh(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Five faces of unequal areas, some wound clockwise, on a 300 px canvas."""
    rng = np.random.default_rng(seed)
    rest = rng.uniform(0.0, 300.0, size=(7, 2))
    faces = np.array([[0, 1, 2], [2, 1, 3], [3, 4, 5], [5, 6, 0], [1, 4, 6]])
    return rest, faces


@pytest.mark.parametrize("frequencies", [1, 2, 3, 5])
def test_face_context_matches_the_docstring_term_by_term(frequencies: int) -> None:
    rest, faces = _mesh(frequencies)
    ctx = face_context(torch.from_numpy(rest), torch.from_numpy(faces), 300.0, frequencies=frequencies)
    assert ctx.shape == (5, face_context_dim(frequencies)) == (5, 3 + 4 * frequencies)
    assert ctx.dtype == torch.float64
    np.testing.assert_allclose(ctx.numpy(), _reference_context(rest, faces, 300.0, frequencies), rtol=1e-12,
                               atol=1e-12)


def test_face_context_default_is_three_frequencies() -> None:
    rest, faces = _mesh()
    assert face_context_dim() == 15
    ctx = face_context(torch.from_numpy(rest), torch.from_numpy(faces), 300.0)
    np.testing.assert_allclose(ctx.numpy(), _reference_context(rest, faces, 300.0, 3), rtol=1e-12, atol=1e-12)


def test_face_context_keeps_float32_and_its_area_ignores_winding() -> None:
    rest, faces = _mesh(1)
    flipped = faces[:, [0, 2, 1]]  # every face wound the other way: the same areas
    ref = _reference_context(rest, faces, 300.0, 3)
    for order in (faces, flipped):
        ctx = face_context(torch.from_numpy(rest).float(), torch.from_numpy(order), 300.0)
        assert ctx.dtype == torch.float32
        np.testing.assert_allclose(ctx.numpy(), ref, rtol=0, atol=2e-5)


def test_degenerate_faces_give_finite_log_areas() -> None:
    """A zero-area face counts as ``tiny`` (the dtype's): a finite, very negative log area."""
    rest = torch.tensor([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0], [8.0, 0.0]], dtype=torch.float64)
    faces = torch.tensor([[0, 1, 2], [0, 1, 3]])  # the second face is a segment
    log_area = face_context(rest, faces, 8.0)[:, -1]
    tiny = torch.finfo(torch.float64).tiny
    torch.testing.assert_close(log_area, torch.tensor([math.log(2.0), math.log(tiny / 4.0)], dtype=torch.float64))
    # every face degenerate: the mean is tiny too, and each relative area is 1
    flat = face_context(rest, torch.tensor([[0, 1, 3], [1, 3, 0]]), 8.0)[:, -1]
    assert torch.equal(flat, torch.zeros(2, dtype=torch.float64))


@pytest.mark.parametrize(("vertices", "faces", "message"), [
    ((4, 3), (2, 3), "rest_vertices must be (V, 2), got (4, 3)"),
    ((4,), (2, 3), "rest_vertices must be (V, 2), got (4,)"),
    ((2, 4, 2), (2, 3), "rest_vertices must be (V, 2), got (2, 4, 2)"),
    ((4, 2), (2, 4), "faces must be (F, 3), got (2, 4)"),
    ((4, 2), (6,), "faces must be (F, 3), got (6,)"),
    ((4, 2), (1, 2, 3), "faces must be (F, 3), got (1, 2, 3)"),
])
def test_face_context_refuses_bad_shapes(vertices: tuple[int, ...], faces: tuple[int, ...], message: str) -> None:
    with pytest.raises(ValueError) as caught:
        face_context(torch.zeros(vertices), torch.zeros(faces, dtype=torch.int64), 8.0)
    assert str(caught.value) == message


@pytest.mark.parametrize(("dtype", "frequencies"), [(torch.float64, 1), (torch.float64, 2), (torch.float32, 3)])
def test_time_features_match_the_docstring(dtype: torch.dtype, frequencies: int) -> None:
    tau = np.array([0.0, 0.1, 0.37, 0.5, 0.81, 1.0])
    out = time_features(torch.tensor(tau, dtype=dtype), frequencies)
    assert out.shape == (6, 1 + 2 * frequencies) and out.dtype == dtype
    angles = 2.0 * math.pi * tau[:, None] * np.arange(1, frequencies + 1)
    ref = np.concatenate((tau[:, None], np.sin(angles), np.cos(angles)), axis=1)
    tol = 1e-12 if dtype == torch.float64 else 2e-6
    np.testing.assert_allclose(out.double().numpy(), ref, rtol=0, atol=tol)


def test_features_stay_on_the_inputs_device() -> None:
    """Everything is made on the inputs' device (meta tensors place without computing, and a CPU
    tensor mixed in fails: it stands in for CUDA in a CPU test)."""
    rest = torch.empty(7, 2, device="meta")
    faces = torch.empty(5, 3, dtype=torch.int64, device="meta")
    ctx = face_context(rest, faces, 300.0)
    assert ctx.device.type == "meta" and ctx.shape == (5, 15)
    times = time_features(torch.empty(6, dtype=torch.float64, device="meta"), 2)
    assert times.device.type == "meta" and times.shape == (6, 5) and times.dtype == torch.float64
