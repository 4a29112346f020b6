"""FlexiClip: locality-preserving free-form clipart animation.

>>> import flexiclip
>>> cfg = flexiclip.RunConfig.from_options({"clipart": flexiclip.example_path("pip.svg"),
...                                          "out": "runs/pip", "motion": "wave"})
>>> flexiclip.animate(cfg)  # doctest: +SKIP

Everything is imported on first use, so ``import flexiclip`` stays light: the
entry points of :mod:`flexiclip.api` (:func:`animate`, :func:`prepare`,
:func:`export_run`, :func:`compute_metrics`), :class:`RunConfig`, the building blocks
(:func:`load`, :class:`Clipart`, :class:`Mesh`, :class:`Rig`, :func:`build_mesh`,
:class:`PoissonSolver`), the built-in motions (:func:`motion_names`,
:func:`builtin_motion`) and the bundled examples (:data:`EXAMPLES`, :func:`example_path`).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: Public name → (module, attribute there).
_LAZY: dict[str, tuple[str, str]] = {
    "animate": ("flexiclip.api", "animate"),
    "prepare": ("flexiclip.api", "prepare"),
    "export_run": ("flexiclip.api", "export_run"),
    "compute_metrics": ("flexiclip.api", "compute_metrics"),
    "RunResult": ("flexiclip.api", "RunResult"),
    "PrepareResult": ("flexiclip.api", "PrepareResult"),
    "RunConfig": ("flexiclip.train.config", "RunConfig"),
    "load": ("flexiclip.clipart.load", "load"),
    "Clipart": ("flexiclip.clipart.clipart", "Clipart"),
    "Mesh": ("flexiclip.mesh.mesh", "Mesh"),
    "Rig": ("flexiclip.rig.rig", "Rig"),
    "build_mesh": ("flexiclip.mesh.build_mesh", "build_mesh"),
    "PoissonSolver": ("flexiclip.deform.poisson_solver", "PoissonSolver"),
    "motion_names": ("flexiclip.motion.presets", "available_motions"),
    "builtin_motion": ("flexiclip.motion.presets", "build_keyframes"),
    "EXAMPLES": ("flexiclip.examples", "EXAMPLES"),
    "example_path": ("flexiclip.examples", "example_path"),
}

__all__ = [*_LAZY, "__version__"]

if TYPE_CHECKING:  # pragma: no cover
    from flexiclip.api import PrepareResult, RunResult, animate, compute_metrics, export_run, prepare
    from flexiclip.clipart.clipart import Clipart
    from flexiclip.clipart.load import load
    from flexiclip.deform.poisson_solver import PoissonSolver
    from flexiclip.examples import EXAMPLES, example_path
    from flexiclip.mesh.build_mesh import build_mesh
    from flexiclip.mesh.mesh import Mesh
    from flexiclip.motion.presets import available_motions as motion_names
    from flexiclip.motion.presets import build_keyframes as builtin_motion
    from flexiclip.rig.rig import Rig
    from flexiclip.train.config import RunConfig


def __getattr__(name: str) -> Any:
    """Import a public name's module on first use, so ``import flexiclip`` stays light."""
    if name not in _LAZY:
        raise AttributeError(f"module 'flexiclip' has no attribute {name!r}")
    module, attribute = _LAZY[name]
    value = getattr(import_module(module), attribute)
    globals()[name] = value  # the next access is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
