"""FlexiClip: locality-preserving free-form clipart animation."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from flexiclip.clipart.load import load

__version__ = "0.1.0"
__all__ = ["load", "build_mesh", "PoissonSolver", "__version__"]

if TYPE_CHECKING:  # pragma: no cover
    from flexiclip.deform.poisson_solver import PoissonSolver
    from flexiclip.mesh.build_mesh import build_mesh


def __getattr__(name: str) -> Any:
    """Import the mesh and torch-backed parts on first use, so ``import flexiclip`` stays light."""
    if name == "build_mesh":
        from flexiclip.mesh.build_mesh import build_mesh

        return build_mesh
    if name == "PoissonSolver":
        from flexiclip.deform.poisson_solver import PoissonSolver

        return PoissonSolver
    raise AttributeError(f"module 'flexiclip' has no attribute {name!r}")
