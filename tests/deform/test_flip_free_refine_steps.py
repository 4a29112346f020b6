"""flip_free_refine: the Levenberg–Marquardt steps, acceptance, damping and stopping rule of the docstring,
iterate by iterate, against a NumPy transcription; the fall-back's messages and the documented defaults."""

from __future__ import annotations

import inspect
import logging

import numpy as np
import pytest
import torch

from flexiclip.deform.flip_free_refine import flip_free_refine
from flexiclip.mesh.jacobians import jacobians, rest_edge_inverse
from flexiclip.mesh.nearest_rotation import nearest_rotation

from tests.deform.test_flip_free_refine import _grid, _square_fold


def _documented_steps(rest: torch.Tensor, faces: torch.Tensor, posed: torch.Tensor, weight: float, max_iter: int,
                      rounds: int, movable: np.ndarray, min_det: float = 0.2) -> tuple[np.ndarray, bool]:
    """The docstring's Levenberg–Marquardt over the ``movable`` vertices of every frame of ``posed`` ``(n, V, 2)``:
    each round starts every frame at damping 1e-3; a step solves ``(H + λ diag H + 1e-12) s = −g`` (``H``, ``g``
    the Gauss–Newton system of the two residuals, over the faces with a movable corner); a frame takes it if it
    lowers the frame's energy (then λ /= 3), else stays (λ ×= 10); it stops once a step it takes gains less than
    1e-7 of its energy, or once λ > 1e10; the round ends when every frame has stopped, or after ``max_iter``
    steps. No face folded ends the rounds; else ``w`` grows tenfold. Returns ``(n, m, 2)`` the movable vertices
    and whether no face is folded."""
    inverse = rest_edge_inverse(rest, faces)
    jac = jacobians(posed, inverse, faces)
    target = torch.where((torch.linalg.det(jac) <= 0)[..., None, None], nearest_rotation(jac), jac).numpy()
    inv, corners, v, r = inverse.numpy(), faces.numpy(), posed.numpy(), rest.numpy()
    ax, ay = r[corners[:, 1]] - r[corners[:, 0]], r[corners[:, 2]] - r[corners[:, 0]]
    area = 0.5 * np.abs(ax[:, 0] * ay[:, 1] - ax[:, 1] * ay[:, 0])
    area = area / area.sum()
    free = np.flatnonzero(movable)
    slot = {int(u): i for i, u in enumerate(free)}
    near = np.flatnonzero(movable[corners].any(axis=1))
    coef = np.concatenate([-(inv[:, :1] + inv[:, 1:]), inv], axis=1)  # (F, 3, 2): ∇V[r, c] = Σ_k coef[k, c] V_k[r]
    m = free.size

    def jac_at(k: int, x: np.ndarray) -> np.ndarray:  # (Fn, 2, 2)
        q = v[k].copy()
        q[free] = x
        q = q[corners[near]]
        return np.stack([q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]], axis=-1) @ inv[near]

    def det(j: np.ndarray) -> np.ndarray:
        return j[:, 0, 0] * j[:, 1, 1] - j[:, 0, 1] * j[:, 1, 0]

    def energy(k: int, j: np.ndarray, w: float) -> float:
        fit = ((j - target[k][near]) ** 2).sum((1, 2))
        return float((area[near] * (fit + w * np.maximum(min_det - det(j), 0) ** 2)).sum())

    # ∂∇V_f[r, c] / ∂x[u, s] = δ_rs · grad[f, c, u]
    grad = np.zeros((near.size, 2, m))
    for row, f in enumerate(near):
        for c in range(3):
            if int(corners[f, c]) in slot:
                grad[row, :, slot[int(corners[f, c])]] += coef[f, c]
    a = area[near]
    hess_fit = np.kron(np.einsum("f,fcu,fcv->uv", a, grad, grad), np.eye(2))

    def systems(k: int, x: np.ndarray, w: float) -> tuple[np.ndarray, np.ndarray]:
        """Gauss–Newton ``H`` ``(2m, 2m)`` and ``g`` ``(2m,)``, unknowns ordered (vertex, coordinate)."""
        j = jac_at(k, x)
        active = np.maximum(min_det - det(j), 0.0)
        cof = np.stack([np.stack([j[:, 1, 1], -j[:, 1, 0]], -1), np.stack([-j[:, 0, 1], j[:, 0, 0]], -1)], -2)
        grad_det = np.einsum("frc,fcu->fur", cof, grad).reshape(near.size, 2 * m)
        on = w * a * (active > 0)
        g = np.einsum("f,frc,fcu->ur", a, j - target[k][near], grad).reshape(2 * m) - grad_det.T @ (on * active)
        return hess_fit + grad_det.T @ (on[:, None] * grad_det), g

    n = v.shape[0]
    x = v[:, free].copy()
    w = weight
    unfolded = False
    for _ in range(rounds):
        damping, done = np.full(n, 1e-3), np.zeros(n, dtype=bool)
        e = np.array([energy(k, jac_at(k, x[k]), w) for k in range(n)])
        for _ in range(max_iter):
            for k in range(n):
                hess, g = systems(k, x[k], w)
                hess = hess + np.diag(damping[k] * np.diag(hess) + 1e-12)
                trial = x[k] + np.linalg.solve(hess, -g).reshape(m, 2) * (not done[k])
                e_trial = energy(k, jac_at(k, trial), w)
                better = e_trial < e[k] and not done[k]
                if better and e[k] - e_trial <= 1e-7 * e[k]:
                    done[k] = True
                if better:
                    x[k], e[k] = trial, e_trial
                damping[k] = damping[k] / 3.0 if better else damping[k] * 10.0
                done[k] |= damping[k] > 1e10
            if done.all():
                break
        unfolded = all((det(jac_at(k, x[k])) > 0).all() for k in range(n))
        if unfolded:
            break
        w *= 10.0
    return x, unfolded


@pytest.mark.parametrize(("scale", "weight", "rounds", "pushes", "centre"),
                         [(1.0, 1e3, 1, (1.6, 1.3), (0.3, 0.6)), (1000.0, 1e3, 1, (1.6, 1.3), (0.3, 0.6)),
                          (1.0, 1e-3, 8, (1.6, 1.3), (0.3, 0.6)), (1.0, 1e5, 1, (3.0, 1.05), (0.3, 0.6)),
                          (1.0, 1e5, 1, (5.0, 1.02), (0.15, 0.8))])
def test_each_iterate_follows_the_documented_levenberg_marquardt(scale: float, weight: float, rounds: int,
                                                                 pushes: tuple[float, ...],
                                                                 centre: tuple[float, float], caplog) -> None:
    """After 1, 2, 3, … steps the local solve is where the documented rule puts it (to 1e-13 of the mesh's size;
    the two agree to ~1e-15): an off-centre square turned 30° with two frames that fold by different amounts
    (they stop at different steps), at 1000× its size (the 1e-12 on the diagonal then counts), from a weight
    that needs six rounds, a stiff barrier, and a deep fold whose energy ends near 130 beside a shallow one
    (the relative stopping test then differs from an absolute one)."""
    caplog.set_level(logging.DEBUG, logger="flexiclip.deform.flip_free_refine")
    rest, faces, posed, fixed = _square_fold(pushes, centre, 30.0)
    rest, posed = rest * scale, posed * scale
    for max_iter in (1, 2, 3, 4, 6, 9, 14, 25, 60):
        want, unfolded = _documented_steps(rest, faces, posed, weight, max_iter, rounds, np.arange(5) == 4)
        out = flip_free_refine(posed, rest, faces, fixed, barrier_weight=weight, max_iter=max_iter, rounds=rounds)
        said = caplog.records[-1].getMessage()
        if not unfolded:  # a fold left: the whole-mesh L-BFGS takes over
            assert "the local solve left a fold" in said, max_iter
            continue
        assert "unfolded by the local solve" in said, max_iter
        np.testing.assert_allclose(out[:, 4].numpy(), want[:, 0], rtol=0, atol=1e-13 * scale, err_msg=f"{max_iter}")


@pytest.mark.parametrize(("push", "rings"), [((1.6, 0.0), 1), ((2.5, 0.3), 1)])
def test_on_a_grid_the_rejected_steps_raise_the_damping_as_documented(push: tuple[float, float], rings: int,
                                                                      caplog) -> None:
    """Many free vertices (the 14 within a ring of the fold on a 7 × 7 grid): the energy is no longer convex
    and some steps raise it (3 and 5 of them are rejected); every iterate is still the documented one."""
    caplog.set_level(logging.DEBUG, logger="flexiclip.deform.flip_free_refine")
    n = 7
    rest, faces, border = _grid(n)
    posed = rest[None].clone()
    posed[0, 3 * n + 3] += torch.tensor(push, dtype=torch.float64)
    flipped = (torch.linalg.det(jacobians(posed, rest_edge_inverse(rest, faces), faces)) <= 0)[0]
    region = np.zeros(n * n, dtype=bool)
    region[faces[flipped].flatten().numpy()] = True
    for _ in range(rings):
        region[faces.numpy()[region[faces.numpy()].any(axis=1)].flatten()] = True
    region[border.numpy()] = False
    for max_iter in (1, 2, 3, 5, 8, 13, 100):
        want, unfolded = _documented_steps(rest, faces, posed, 1e3, max_iter, 1, region)
        out = flip_free_refine(posed, rest, faces, border, max_iter=max_iter, rounds=1, rings=rings)
        said = caplog.records[-1].getMessage()
        if not unfolded:
            assert "the local solve left a fold" in said, max_iter
            continue
        assert "unfolded by the local solve" in said, max_iter
        np.testing.assert_allclose(out[0, np.flatnonzero(region)].numpy(), want[0], rtol=0, atol=1e-12,
                                   err_msg=f"{max_iter}")


def test_the_solver_taken_and_why_are_logged(caplog) -> None:
    """The DEBUG messages name the solver, the frames and the reason for the fall-back, word for word."""
    caplog.set_level(logging.DEBUG, logger="flexiclip.deform.flip_free_refine")
    rest, faces, posed, fixed = _square_fold((1.6, 1.3))

    def said() -> str:
        return caplog.records[-1].getMessage()

    flip_free_refine(posed, rest, faces, fixed)
    assert said() == "flip_free_refine: 2 frames unfolded by the local solve (1 moving vertices)"
    flip_free_refine(posed, rest, faces, fixed, rings=0)
    assert said() == "flip_free_refine: 2 frames refined by the whole-mesh L-BFGS (rings=0)"
    # from w = 1e-6 the 8 rounds end at w = 10, below the 100 that unfolds these squares: a fold is left
    flip_free_refine(posed, rest, faces, fixed, barrier_weight=1e-6)
    assert said() == "flip_free_refine: 2 frames refined by the whole-mesh L-BFGS (the local solve left a fold)"
    grid, grid_faces, border = _grid(25)
    pose = grid[None].clone()
    pose[0, 12 * 25 + 12] += torch.tensor([1.6, 0.0], dtype=torch.float64)
    flip_free_refine(pose, grid, grid_faces, border, rings=30, max_iter=5, rounds=1)
    assert said() == ("flip_free_refine: 1 frames refined by the whole-mesh L-BFGS "
                      "(529 moving vertices: too many for the local solve)")


def test_the_defaults_are_the_documented_ones() -> None:
    params = inspect.signature(flip_free_refine).parameters
    assert {k: params[k].default for k in ("min_det", "barrier_weight", "max_iter", "rounds", "rings")} == {
        "min_det": 0.2, "barrier_weight": 1e3, "max_iter": 300, "rounds": 8, "rings": 4}
    # a stiff fold on a grid that the local solve has not finished after 300 steps: the default is 300
    n = 7
    rest, faces, border = _grid(n)
    posed = rest[None].clone()
    posed[0, 3 * n + 3] += torch.tensor([1.2, 1.2], dtype=torch.float64)
    by_default = flip_free_refine(posed, rest, faces, border, barrier_weight=1e5, rounds=1, rings=1)
    assert torch.equal(by_default, flip_free_refine(posed, rest, faces, border, barrier_weight=1e5, max_iter=300,
                                                    rounds=1, rings=1))
    assert not torch.equal(by_default, flip_free_refine(posed, rest, faces, border, barrier_weight=1e5, max_iter=301,
                                                        rounds=1, rings=1))


def test_the_fallback_is_l_bfgs_with_a_strong_wolfe_line_search_gradient_tolerance_1e_12_and_20_pairs(
        monkeypatch) -> None:
    made: list[dict] = []
    real = torch.optim.LBFGS

    def recording(params, **options):  # type: ignore[no-untyped-def]
        made.append(options)
        return real(params, **options)

    monkeypatch.setattr(torch.optim, "LBFGS", recording)
    rest, faces, posed, fixed = _square_fold((1.6,))
    flip_free_refine(posed, rest, faces, fixed, rings=0, max_iter=17)
    assert made == [{"max_iter": 17, "history_size": 20, "line_search_fn": "strong_wolfe", "tolerance_grad": 1e-12}]
