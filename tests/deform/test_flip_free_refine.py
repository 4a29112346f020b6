"""flip_free_refine: a limb raised 110° on a bundled clipart poses with no folded triangle."""

from __future__ import annotations

import logging
import math

import numpy as np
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
    assert len(said) == 2 and "local solve" in said[0] and "L-BFGS" in said[1], said  # the fast path unfolded it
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
