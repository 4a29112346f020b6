"""FlexiClip: locality-preserving free-form clipart animation."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from flexiclip.clipart.load import load

__version__ = "0.1.0"
__all__ = ["load", "PoissonSolver", "__version__"]

if TYPE_CHECKING:  # pragma: no cover
    from flexiclip.deform.poisson_solver import PoissonSolver


def __getattr__(name: str) -> Any:
    """Import torch-backed parts on first use, so ``import flexiclip`` stays light."""
    if name == "PoissonSolver":
        from flexiclip.deform.poisson_solver import PoissonSolver

        return PoissonSolver
    raise AttributeError(f"module 'flexiclip' has no attribute {name!r}")
