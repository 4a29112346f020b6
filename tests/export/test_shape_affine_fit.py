import numpy as np

from flexiclip.export.shape_affine_fit import shape_affine_fit


def test_exact_for_affine_motion_over_frames():
    rng = np.random.default_rng(0)
    rest = rng.uniform(0, 256, size=(17, 2))
    a = rng.normal(size=(5, 2, 2)) + np.eye(2)
    b = rng.normal(scale=20, size=(5, 2))
    moved = np.einsum("nij,pj->npi", a, rest) + b[:, None, :]
    m = shape_affine_fit(rest, moved)
    assert m.shape == (5, 2, 3)
    np.testing.assert_allclose(m[..., :2], a, atol=1e-9)
    np.testing.assert_allclose(m[..., 2], b, atol=1e-7)


def test_identity_at_rest_and_least_squares_optimality():
    rng = np.random.default_rng(1)
    rest = rng.uniform(0, 100, size=(30, 2))
    np.testing.assert_allclose(shape_affine_fit(rest, rest), np.hstack([np.eye(2), np.zeros((2, 1))]), atol=1e-12)
    moved = rest + rng.normal(scale=3.0, size=rest.shape)
    m = shape_affine_fit(rest, moved)
    resid = lambda mat: np.sum((rest @ mat[:, :2].T + mat[:, 2] - moved) ** 2)  # noqa: E731
    best = resid(m)
    for _ in range(20):  # any perturbation of the fit does worse
        assert resid(m + rng.normal(scale=1e-3, size=m.shape)) > best


def test_degenerate_shapes_give_finite_translations():
    point = np.array([[10.0, 20.0]])
    m = shape_affine_fit(point, np.array([[[13.0, 18.0]]]))
    np.testing.assert_allclose(m[0], [[1, 0, 3], [0, 1, -2]], atol=1e-12)
    line = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]])
    m = shape_affine_fit(line, line * [2.0, 1.0] + [5.0, 1.0])
    assert np.isfinite(m).all()
    np.testing.assert_allclose(line @ m[:, :2].T + m[:, 2], line * [2.0, 1.0] + [5.0, 1.0], atol=1e-9)
    np.testing.assert_allclose(m[1, 1], 1.0)  # identity across the line
