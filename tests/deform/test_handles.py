"""HandleDeformer.from_config: a deformer built from its config dataclass uses the config's fields."""

from __future__ import annotations

from flexiclip.deform.arap import ARAPConfig, ARAPDeformer
from flexiclip.deform.poisson_solver import PoissonSolver, PoissonSolverConfig

from tests.deform.test_poisson_solver import _small_mesh


def test_from_config_passes_the_mesh_the_weight_and_the_backend() -> None:
    mesh = _small_mesh()
    for cls, config in ((PoissonSolver, PoissonSolverConfig(constraint_weight=7.5, backend="scipy")),
                        (ARAPDeformer, ARAPConfig(constraint_weight=3.25, backend="scipy"))):
        deformer = cls.from_config(mesh, config)
        assert isinstance(deformer, cls) and deformer.mesh is mesh
        assert deformer.constraint_weight == config.constraint_weight
        factor = deformer.factor if isinstance(deformer, PoissonSolver) else deformer._factor1
        assert factor.backend == "scipy", cls  # not "auto"'s pick (cholespy where installed)
