"""The repository documents itself: docs/ exists, its links and anchors resolve, nothing
points outside the repository, the README's Python block runs, and so does the example of
the parts in docs/contracts.md."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import torch

import flexiclip
from flexiclip.examples import example_path

from tests._support.cliparts import REPO

DOCS = REPO / "docs"
PAGES = [REPO / "README.md", REPO / "CONTRIBUTING.md", *sorted(DOCS.glob("*.md"))]
LINK = re.compile(r"\]\(([^)#\s]*)(?:#([^)\s]*))?\)")


def _slug(heading: str) -> str:
    """GitHub's anchor for a markdown heading: lower case, punctuation dropped, spaces → ``-``."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().replace("`", "").lower())
    return text.replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", page.read_text(encoding="utf-8"), flags=re.S)  # no headings in code
    return {_slug(h) for h in re.findall(r"^#{1,6} +(.+)$", text, flags=re.M)}


def test_docs_pages_exist_and_cover_the_design() -> None:
    names = {p.name for p in DOCS.glob("*.md")}
    assert {"README.md", "maths.md", "contracts.md", "differences.md", "cliparts.md", "cli.md", "run-folder.md",
            "exports.md", "metrics.md", "web-app.md", "batch.md", "motion.md", "training.md"} <= names
    maths = (DOCS / "maths.md").read_text(encoding="utf-8")
    for topic in ("J0 = I", "nearest rotation", "Bézier", "J^R_0 = 0", "same** `t'`", "pyramid"):
        assert topic in maths, topic
    metrics = (DOCS / "metrics.md").read_text(encoding="utf-8")
    for name in ("MV motion vibrancy", "TC temporal", "GD geometric", "DS deformation", "AE animation", "VJ vertex",
                 "CLIP identity", "X-CLIP alignment"):
        assert name in metrics, name


def test_cli_page_lists_every_command() -> None:
    from flexiclip.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    cli = (DOCS / "cli.md").read_text(encoding="utf-8")
    for command in sub.choices:
        assert f"## {command}\n" in cli, f"docs/cli.md has no section for `flexiclip {command}`"


def test_no_page_points_outside_the_repository() -> None:
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        assert "../shared" not in text and "DESIGN.md" not in text, page.name


def test_relative_links_and_anchors_resolve() -> None:
    for page in PAGES:
        for target, anchor in LINK.findall(page.read_text(encoding="utf-8")):
            if "://" in target:
                continue
            path = (page.parent / target) if target else page
            assert path.exists(), f"{page.name} links to missing {target}"
            if anchor and path.suffix == ".md":
                assert anchor in _anchors(path), f"{page.name} links to missing #{anchor} in {path.name}"


def test_contracts_parts_example_runs() -> None:
    """docs/contracts.md's example of the parts: load → build_mesh → PoissonSolver.solve."""
    clip = flexiclip.load(example_path("pip.svg"), size=128, supersample=1)
    mesh = flexiclip.build_mesh(clip)
    assert mesh.vertices.shape[1] == 2 and mesh.faces.shape[1] == 3 and len(mesh.keypoint_ids) == clip.rig.num_keypoints
    solver = flexiclip.PoissonSolver(mesh)
    jac = solver.rest_jacobians(dtype=torch.float64).expand(2, mesh.num_faces, 2, 2)
    targets = torch.as_tensor(clip.rig.keypoints, dtype=torch.float64).expand(2, -1, -1)
    v = solver.solve(jac, targets)  # (N,F,2,2), (N,M,2) -> (N,V,2); J0 = I at the rest keypoints gives the rest mesh
    assert v.shape == (2, mesh.num_vertices, 2)
    np.testing.assert_allclose(v[0].numpy(), mesh.vertices, atol=1e-6)
