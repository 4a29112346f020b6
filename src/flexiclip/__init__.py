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

#: Module → the public names it gives the package.
_EXPORTS: dict[str, tuple[str, ...]] = {
    "flexiclip.api": ("animate", "prepare", "export_run", "compute_metrics", "RunResult", "PrepareResult"),
    "flexiclip.train.config": ("RunConfig",),
    "flexiclip.clipart.load": ("load",),
    "flexiclip.clipart.clipart": ("Clipart",),
    "flexiclip.rig.rig": ("Rig",),
    "flexiclip.mesh.mesh": ("Mesh",),
    "flexiclip.mesh.build_mesh": ("build_mesh",),
    "flexiclip.deform.poisson_solver": ("PoissonSolver",),
    "flexiclip.examples": ("EXAMPLES", "example_path"),
}
#: Public name → (module, attribute there): every export, the built-in motions under shorter names.
_LAZY: dict[str, tuple[str, str]] = {
    **{name: (module, name) for module, names in _EXPORTS.items() for name in names},
    "motion_names": ("flexiclip.motion.presets", "available_motions"),
    "builtin_motion": ("flexiclip.motion.presets", "build_keyframes"),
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
