"""The repository documents itself: docs/ exists, its links resolve, nothing points outside
the repository, and the README's Python example runs."""

from __future__ import annotations

import re

import numpy as np
import torch

import flexiclip
from flexiclip.examples import example_path

from conftest import REPO

DOCS = REPO / "docs"
PAGES = [REPO / "README.md", REPO / "CONTRIBUTING.md", *sorted(DOCS.glob("*.md"))]


def test_docs_pages_exist_and_cover_the_design() -> None:
    names = {p.name for p in DOCS.glob("*.md")}
    assert {"README.md", "maths.md", "contracts.md", "differences.md", "cliparts.md"} <= names
    maths = (DOCS / "maths.md").read_text(encoding="utf-8")
    for topic in ("J0 = I", "nearest rotation", "Bézier", "J^R_0 = 0", "same** `t'`", "pyramid", "Metrics"):
        assert topic in maths, topic


def test_no_page_points_outside_the_repository() -> None:
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        assert "../shared" not in text and "DESIGN.md" not in text, page.name


def test_relative_links_resolve() -> None:
    for page in PAGES:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text(encoding="utf-8")):
            if "://" not in target:
                assert (page.parent / target).exists(), f"{page.name} links to missing {target}"


def test_readme_python_example_runs() -> None:
    clip = flexiclip.load(example_path("pip.svg"), size=128, supersample=1)
    mesh = flexiclip.build_mesh(clip)
    assert mesh.vertices.shape[1] == 2 and mesh.faces.shape[1] == 3 and len(mesh.keypoint_ids) == clip.rig.num_keypoints
    solver = flexiclip.PoissonSolver(mesh)
    jac = solver.rest_jacobians(dtype=torch.float64).expand(2, mesh.num_faces, 2, 2)
    targets = torch.as_tensor(clip.rig.keypoints, dtype=torch.float64).expand(2, -1, -1)
    v = solver.solve(jac, targets)  # (N,F,2,2), (N,M,2) -> (N,V,2); J0 = I at the rest keypoints gives the rest mesh
    assert v.shape == (2, mesh.num_vertices, 2)
    np.testing.assert_allclose(v[0].numpy(), mesh.vertices, atol=1e-6)
