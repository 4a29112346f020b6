"""flip_free_refine: a limb raised 110° on a bundled clipart poses with no folded triangle."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
import scipy.optimize
import torch

from flexiclip.clipart.load import load
from flexiclip.deform.flip_free_refine import flip_free_refine
from flexiclip.deform.poisson_solver import PoissonSolver
from flexiclip.mesh.build_mesh import MeshConfig, build_mesh
from flexiclip.mesh.jacobians import jacobians, rest_edge_inverse
from flexiclip.mesh.nearest_rotation import nearest_rotation
from flexiclip.rig.limb_chains import limb_chains, rotate_about, wave_limb

from tests._support.cliparts import EXAMPLES
from tests._support.meshes import signed_areas

CLIPARTS = EXAMPLES / "cliparts"


def _raise_and_wave(rest: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Rest, the wave limb turned rigidly 110° up about its base, ±20° swings: ``(5, M, 2)``."""
    limb = wave_limb(rest, limb_chains(edges, rest.shape[0]))
    side = 1.0 if rest[limb.tip, 0] >= rest[:, 0].mean() else -1.0
    up = -side * math.radians(110.0)
    poses = []
    for angle in (0.0, up, up + math.radians(20.0), up - math.radians(20.0), 0.0):
        pose = rest.copy()
        pose[list(limb.chain)] = rotate_about(rest[list(limb.chain)], rest[limb.base], angle)
        poses.append(pose)
    return np.stack(poses)


def test_raised_limb_unfolds_and_keeps_keypoints() -> None:
    clip = load(CLIPARTS / "girl.svg", size=128)
    mesh = build_mesh(clip)
    solver = PoissonSolver(mesh)
    poses = torch.as_tensor(_raise_and_wave(clip.rig.keypoints, clip.rig.edges), dtype=torch.float64)
    # the project's rotation-aware posing: Poisson solve, then 5 local/global iterations
    posed = solver.solve(solver.rest_jacobians(torch.float64), poses)
    for _ in range(5):
        posed = solver.solve(nearest_rotation(solver.jacobians(posed)), poses)
    faces = np.asarray(mesh.faces)
    rest_sign = np.sign(signed_areas(mesh.vertices, faces))
    before = np.sign(signed_areas(posed.numpy(), faces)) != rest_sign
    assert before.sum() > 0  # the 110° raise folds the plain posing at the shoulder

    fixed = torch.as_tensor(np.asarray(mesh.handle_vertex), dtype=torch.int64)
    refined = flip_free_refine(posed, torch.as_tensor(mesh.vertices), torch.as_tensor(faces), fixed)
    after = np.sign(signed_areas(refined.numpy(), faces)) != rest_sign
    assert after.sum() == 0
    assert torch.equal(refined[:, fixed], posed[:, fixed])  # handles stay exactly
    ids = np.asarray(mesh.keypoint_ids)
    assert float((refined[:, ids] - poses).norm(dim=-1).max()) < 1e-2  # key poses reproduced
    assert torch.equal(refined[0], posed[0]) and torch.equal(refined[-1], posed[-1])  # unfolded frames untouched
    assert float((refined - posed).norm(dim=-1).max()) < 10.0  # a local fix, not a new pose


def test_mesh_without_flips_is_returned_unchanged() -> None:
    rest = torch.tensor([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]], dtype=torch.float64)
    faces = torch.tensor([[0, 1, 2], [1, 3, 2]])
    theta = 0.3
    rot = torch.tensor([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]], dtype=torch.float64)
    posed = (rest @ rot.T * 1.5)[None]
    out = flip_free_refine(posed, rest, faces, torch.tensor([0]))
    assert torch.equal(out, posed)


def test_folded_square_is_unfolded() -> None:
    # vertex 3 pushed across the diagonal folds face (1, 3, 2); the corners 0, 1, 2 are held
    rest = torch.tensor([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.5]], dtype=torch.float64)
    faces = torch.tensor([[0, 1, 4], [1, 3, 4], [3, 2, 4], [2, 0, 4]])
    posed = rest.clone()
    posed[4] = torch.tensor([1.6, 1.6])  # the centre pushed out past corner 3: faces fold
    posed = posed[None]
    fixed = torch.tensor([0, 1, 2, 3])
    areas = lambda v: signed_areas(v.numpy(), faces.numpy())  # noqa: E731
    assert (np.sign(areas(posed)) != np.sign(areas(rest))).any()
    out = flip_free_refine(posed, rest, faces, fixed)
    assert (np.sign(areas(out)) == np.sign(areas(rest))).all()
    assert torch.equal(out[:, fixed], posed[:, fixed])


def test_local_solve_matches_the_whole_mesh_solve(caplog) -> None:
    """A fold of a few faces: the local Levenberg–Marquardt gives the whole-mesh L-BFGS mesh."""
    caplog.set_level(logging.DEBUG, logger="flexiclip.deform.flip_free_refine")
    clip = load(CLIPARTS / "girl.svg", size=128)
    # the solver's case: this mesh (every outline point kept) and vertex give a fold of a few faces whose
    # local and whole-mesh minimisers agree; on the default mesh the same push makes a larger fold, where
    # the local solve ends 1 px from L-BFGS's (energy 1.6 % higher)
    mesh = build_mesh(clip, MeshConfig(min_outline_spacing=0.0))
    rest = torch.as_tensor(mesh.vertices, dtype=torch.float64)
    faces = torch.as_tensor(np.asarray(mesh.faces), dtype=torch.int64)
    fixed = torch.as_tensor(np.asarray(mesh.handle_vertex), dtype=torch.int64)
    # push one interior vertex across its one-ring in two frames: a small local fold
    free = np.setdiff1d(np.arange(rest.shape[0]), fixed.numpy())
    ring_size = np.bincount(faces.flatten().numpy(), minlength=rest.shape[0])
    v = int(free[np.argmax(ring_size[free])])
    neighbour = int(faces[(faces == v).any(dim=1)][0][faces[(faces == v).any(dim=1)][0] != v][0])
    posed = rest[None].repeat(3, 1, 1).clone()
    for frame, amount in ((1, 1.6), (2, 2.2)):
        posed[frame, v] = rest[v] + amount * (rest[neighbour] - rest[v])
    areas = lambda x: signed_areas(x.numpy(), faces.numpy())  # noqa: E731
    rest_sign = np.sign(areas(rest))
    assert (np.sign(areas(posed)) != rest_sign).any()
    local = flip_free_refine(posed, rest, faces, fixed)  # the local solve (few moving vertices)
    whole = flip_free_refine(posed, rest, faces, fixed, rings=0)  # L-BFGS over every free vertex
    said = [r.getMessage() for r in caplog.records if r.name == "flexiclip.deform.flip_free_refine"]
    # the fast path unfolded it (the fallback's message names the local solve too: "... left a fold")
    assert len(said) == 2 and "unfolded by the local solve" in said[0] and "L-BFGS" in said[1], said
    for out in (local, whole):
        assert (np.sign(areas(out)) == rest_sign).all()
        assert torch.equal(out[:, fixed], posed[:, fixed]) and torch.equal(out[0], posed[0])
    # the local minimiser is nearly as good: energy (first round's weight) within 1 % of L-BFGS's over every vertex
    inverse = rest_edge_inverse(rest, faces)
    jac = jacobians(posed, inverse, faces)
    target = torch.where((torch.linalg.det(jac) <= 0)[..., None, None], nearest_rotation(jac), jac)
    ax, ay = rest[faces[:, 1]] - rest[faces[:, 0]], rest[faces[:, 2]] - rest[faces[:, 0]]
    area = 0.5 * (ax[:, 0] * ay[:, 1] - ax[:, 1] * ay[:, 0]).abs()
    area = area / area.sum()

    def energy(x: torch.Tensor) -> float:
        j = jacobians(x, inverse, faces)
        det = torch.linalg.det(j)
        return float((area * (((j - target) ** 2).sum((-1, -2)) + 1e3 * torch.relu(0.2 - det) ** 2)).sum())

    assert energy(local) <= energy(whole) * (1 + 1e-2)
    assert float((local - whole).norm(dim=-1).max()) < 0.5  # and the same mesh but for sub-pixel moves
    assert float((local - posed).norm(dim=-1).max()) > 0.1  # it did move the fold


def _square_fold(pushes: tuple[float, ...], centre: tuple[float, float] = (0.5, 0.5), turn: float = 0.0,
                 ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """The unit square's inner vertex 4 (at ``centre``) pushed out past corner 3 (one frame per push); corners
    held; the whole scene turned by ``turn`` degrees (its edges then off the axes)."""
    rest = torch.tensor([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], centre], dtype=torch.float64)
    faces = torch.tensor([[0, 1, 4], [1, 3, 4], [3, 2, 4], [2, 0, 4]])
    posed = rest[None].repeat(len(pushes), 1, 1).clone()
    for k, push in enumerate(pushes):
        posed[k, 4] = torch.tensor([push, push], dtype=torch.float64)
    c, s = math.cos(math.radians(turn)), math.sin(math.radians(turn))
    rot = torch.tensor([[c, -s], [s, c]], dtype=torch.float64)
    return rest @ rot.T, faces, posed @ rot.T, torch.tensor([0, 1, 2, 3])


def _documented_minimiser(rest: torch.Tensor, faces: torch.Tensor, posed: torch.Tensor, weight: float,
                          min_det: float = 0.2) -> tuple[np.ndarray, bool]:
    """Nelder–Mead on the module docstring's energy over vertex 4 of the one frame ``posed`` (5, 2):
    its minimiser and whether a face is still folded there. One free vertex makes every face's
    Jacobian affine in it, so the energy is convex: one minimiser, whatever the solver."""
    inverse = rest_edge_inverse(rest, faces)
    jac = jacobians(posed, inverse, faces)
    target = torch.where((torch.linalg.det(jac) <= 0)[..., None, None], nearest_rotation(jac), jac).numpy()
    ax, ay = rest[faces[:, 1]] - rest[faces[:, 0]], rest[faces[:, 2]] - rest[faces[:, 0]]
    area = (0.5 * (ax[:, 0] * ay[:, 1] - ax[:, 1] * ay[:, 0]).abs()).numpy()
    area = area / area.sum()
    inv, corners = inverse.numpy(), faces.numpy()

    def at(p: np.ndarray) -> np.ndarray:  # (F, 2, 2) Jacobians [q1 − q0, q2 − q0] E⁻¹
        v = posed.numpy().copy()
        v[4] = p
        q = v[corners]
        return np.stack([q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]], axis=-1) @ inv

    def energy(p: np.ndarray) -> float:
        j = at(p)
        det = j[:, 0, 0] * j[:, 1, 1] - j[:, 0, 1] * j[:, 1, 0]
        return float((area * (((j - target) ** 2).sum((-1, -2)) + weight * np.maximum(min_det - det, 0) ** 2)).sum())

    best = scipy.optimize.minimize(energy, posed[4].numpy(), method="Nelder-Mead",
                                   options={"xatol": 1e-10, "fatol": 1e-15, "maxiter": 5000}).x
    return best, bool((np.linalg.det(at(best)) <= 0).any())


@pytest.mark.parametrize("rings", [4, 0], ids=["local", "whole-mesh"])
@pytest.mark.parametrize(("barrier_weight", "centre", "turn"),
                         [(1e3, (0.5, 0.5), 0.0), (1e-3, (0.5, 0.5), 0.0), (1e3, (0.3, 0.6), 0.0),
                          (1e3, (0.3, 0.6), 30.0)])
def test_each_frame_ends_at_the_energy_minimum_of_the_first_weight_that_unfolds(
        rings: int, barrier_weight: float, centre: tuple[float, float], turn: float, caplog) -> None:
    """Both solvers minimise the documented energy of each frame; the barrier weight (shared by the
    frames) grows tenfold a round until no frame's minimiser is folded. At 1e3 the first round
    unfolds both squares; from 1e-3 the minimisers at 1e-3 … 10 of the deeper fold are still folded,
    the one at 100 (round 6 of 8) is not. Off centre, the four faces' areas (the energy's weights) differ;
    turned, no edge lies along an axis."""
    caplog.set_level(logging.DEBUG, logger="flexiclip.deform.flip_free_refine")
    pushes = (1.6, 1.3)
    rest, faces, posed, fixed = _square_fold(pushes, centre, turn)
    out = flip_free_refine(posed, rest, faces, fixed, barrier_weight=barrier_weight, rings=rings)
    # one free vertex: the local solve's smallest region unfolds it, without the L-BFGS fallback
    assert ("unfolded by the local solve" if rings else "whole-mesh L-BFGS") in caplog.records[-1].getMessage()
    weight = barrier_weight
    while True:
        found = [_documented_minimiser(rest, faces, posed[k], weight) for k in range(len(pushes))]
        if not any(folded for _, folded in found):
            break
        weight *= 10.0
    if centre == (0.5, 0.5):
        assert weight == pytest.approx(barrier_weight if barrier_weight > 1 else 100.0)
    for k, (expected, _) in enumerate(found):
        np.testing.assert_allclose(out[k, 4].numpy(), expected, atol=1e-6)
    assert torch.equal(out[:, fixed], posed[:, fixed])


def _grid(n: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """An ``n × n`` vertex grid of unit cells, two counter-clockwise triangles a cell; the border held."""
    ij = np.array([(i, j) for j in range(n) for i in range(n)], dtype=np.float64)
    faces = []
    for j in range(n - 1):
        for i in range(n - 1):
            a, b, c, d = j * n + i, j * n + i + 1, (j + 1) * n + i, (j + 1) * n + i + 1
            faces += [[a, b, d], [a, d, c]]
    border = np.flatnonzero((ij == 0).any(axis=1) | (ij == n - 1).any(axis=1))
    return torch.as_tensor(ij), torch.tensor(faces), torch.as_tensor(border)


@pytest.mark.parametrize("given", [1, 2, 3, None])
def test_the_local_solve_moves_exactly_the_free_vertices_within_its_rings(given: int | None, caplog) -> None:
    """Only a neighbourhood of the fold moves: every free vertex within ``rings`` edge steps of a
    folded face's corners (4 by default), and nothing beyond (those stay bit for bit)."""
    rings = 4 if given is None else given
    caplog.set_level(logging.DEBUG, logger="flexiclip.deform.flip_free_refine")
    n = 15
    rest, faces, fixed = _grid(n)
    centre = 7 * n + 7
    posed = rest[None].repeat(2, 1, 1).clone()
    posed[1, centre] = rest[centre] + 1.6 * (rest[centre + 1] - rest[centre])  # past its right neighbour
    folded = np.sign(signed_areas(posed[1].numpy(), faces.numpy())) != np.sign(signed_areas(rest.numpy(),
                                                                                            faces.numpy()))
    assert folded.any()
    # edge steps from the folded faces' corners (breadth-first over the faces' edges)
    edges = {(int(a), int(b)) for f in faces.tolist() for a in f for b in f if a != b}
    steps = np.full(n * n, np.inf)
    frontier = set(faces[torch.as_tensor(folded)].flatten().tolist())
    for d in range(rings + 1):
        steps[list(frontier)] = np.minimum(steps[list(frontier)], d)
        frontier = {b for a, b in edges if a in frontier and steps[b] == np.inf}
    expected = (steps <= rings)
    expected[fixed.numpy()] = False
    out = flip_free_refine(posed, rest, faces, fixed) if given is None else flip_free_refine(posed, rest, faces,
                                                                                            fixed, rings=rings)
    moved = (out[1] - posed[1]).norm(dim=-1).numpy() > 0
    assert "unfolded by the local solve" in caplog.records[-1].getMessage()
    np.testing.assert_array_equal(moved, expected)
    assert torch.equal(out[0], posed[0])


def test_one_folded_triangle_with_one_free_corner_is_unfolded_by_the_local_solve(caplog) -> None:
    """The smallest region: one free vertex in one face (its corner pushed across the held edge)."""
    caplog.set_level(logging.DEBUG, logger="flexiclip.deform.flip_free_refine")
    rest = torch.tensor([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], dtype=torch.float64)
    faces = torch.tensor([[0, 1, 2]])
    posed = rest.clone()[None]
    posed[0, 2] = torch.tensor([0.3, -0.5], dtype=torch.float64)
    out = flip_free_refine(posed, rest, faces, torch.tensor([0, 1]))
    assert "unfolded by the local solve" in caplog.records[-1].getMessage()
    assert signed_areas(out[0].numpy(), faces.numpy())[0] > 0
    assert torch.equal(out[0, :2], posed[0, :2])


def test_the_defaults_are_the_documented_energy_at_weight_1e3() -> None:
    """Called with its defaults (δ = 0.2, w = 1e3) the square ends at that energy's minimiser
    (w = 1001 would put it 1.6e-6 away)."""
    rest, faces, posed, fixed = _square_fold((1.6,))
    out = flip_free_refine(posed, rest, faces, fixed)
    np.testing.assert_allclose(out[0, 4].numpy(), _documented_minimiser(rest, faces, posed[0], 1e3)[0], atol=4e-7)


def test_a_collapsed_face_counts_as_folded() -> None:
    """The centre dragged exactly onto corner 3: two faces of zero area (det 0) are refined open."""
    rest, faces, posed, fixed = _square_fold((1.0,))
    inverse = rest_edge_inverse(rest, faces)
    assert (torch.linalg.det(jacobians(posed, inverse, faces)) == 0).sum() == 2
    out = flip_free_refine(posed, rest, faces, fixed)
    assert (torch.linalg.det(jacobians(out, inverse, faces)) > 0).all()


def test_float32_meshes_are_refined_in_float64_and_given_back_in_float32() -> None:
    rest, faces, posed, fixed = _square_fold((1.6, 1.3))
    rest32, posed32 = rest.float(), posed.float()
    out = flip_free_refine(posed32, rest32, faces, fixed)
    assert out.dtype == torch.float32
    # the same float64 solve as for the float32 values given in float64
    assert torch.equal(out, flip_free_refine(posed32.double(), rest32.double(), faces, fixed).float())
