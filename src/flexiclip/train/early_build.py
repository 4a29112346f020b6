"""The clipart and its mesh, built in the helper process while the command imports torch.

``flexiclip animate`` spends its first 1.2–1.4 s importing torch, and then loads the
clipart (parsing, resvg's texture, the rig) and meshes it: 0.3 s on a drawing, 0.5 s on
an emoji, on one core. :meth:`EarlyBuild.start` forks the helper
(:class:`~flexiclip.helper_process.HelperProcess`) before torch is imported and gives it
that work, read from the command's options; :meth:`EarlyBuild.take` hands the result to
:func:`~flexiclip.train.components.build_components` when it was built from the very
:class:`ClipartSpec` the run's config asks for, and nothing otherwise (the run then
builds its own, as without a helper). The same helper later draws half of the export
frames (:func:`flexiclip.runs.write.write_run_folder`).

This module imports neither torch nor, until its functions run, the clipart and mesh
modules: the command forks the helper right after importing it, and the helper, not the
command, pays for them.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flexiclip.helper_process import HelperJob, HelperLost, HelperProcess

if TYPE_CHECKING:
    from flexiclip.clipart.clipart import Clipart
    from flexiclip.mesh.mesh_config import MeshConfig
    from flexiclip.mesh.mesh import Mesh

log = logging.getLogger(__name__)



def _mesh_config() -> MeshConfig:
    from flexiclip.mesh.mesh_config import MeshConfig

    return MeshConfig()


@dataclass(frozen=True)
class ClipartSpec:
    """What the clipart and its mesh are built from: the fields of
    :class:`~flexiclip.train.config.RunConfig` of the same names (defaults the same, which a
    test holds), path options as strings."""

    clipart: str
    size: int = 256
    keypoints: str | None = None
    skeleton: str | None = None
    layers: str | None = None
    rig: str | None = None
    auto_rig: bool = False
    max_svg_mb: float = 20.0
    max_path_commands: int = 200_000
    mesh: MeshConfig = field(default_factory=_mesh_config)  # (not an option: its defaults)

    @classmethod
    def from_options(cls, options: Mapping[str, Any]) -> ClipartSpec | None:
        """The spec of ``flexiclip animate``'s options (an option ``None`` or left out keeps its
        default); ``None`` without a clipart."""
        if not options.get("clipart"):
            return None
        given: dict[str, Any] = {}
        for name in SPEC_OPTIONS:
            value = options.get(name)
            if value is not None:
                given[name] = str(value) if isinstance(value, Path) else value
        return cls(**given)

    def load(self) -> Clipart:
        """Load the clipart (:func:`~flexiclip.clipart.load.load`)."""
        from flexiclip.clipart.load import load

        opt = lambda v: None if v is None else Path(v)  # noqa: E731
        return load(Path(self.clipart), size=self.size, keypoints=opt(self.keypoints), skeleton=opt(self.skeleton),
                    layers=opt(self.layers), rig=opt(self.rig), auto_rig_only=self.auto_rig,
                    max_svg_bytes=int(self.max_svg_mb * 1e6), max_path_commands=self.max_path_commands)


#: The options of ``flexiclip animate`` that :class:`ClipartSpec` reads: its fields but ``mesh``.
SPEC_OPTIONS = tuple(f.name for f in dataclasses.fields(ClipartSpec) if f.name != "mesh")


def build_clipart_and_mesh(options: Mapping[str, Any]) -> tuple[Clipart, Mesh] | None:
    """The helper's job: the clipart of ``flexiclip animate``'s ``options``
    (:meth:`ClipartSpec.from_options`) and its mesh; ``None`` without a clipart."""
    from flexiclip.mesh.build_mesh import build_mesh

    spec = ClipartSpec.from_options(options)
    if spec is None:
        return None
    clipart = spec.load()
    return clipart, build_mesh(clipart, dataclasses.replace(spec.mesh))


@dataclass
class EarlyBuild:
    """The helper process of one command and the build it was given.

    Attributes
    ----------
    helper : HelperProcess
        The process (the run's writers use it too); :meth:`close` ends it.
    options : dict
        The command's options that the build read.
    job : HelperJob or None
        The build (:func:`build_clipart_and_mesh`), until :meth:`take` has taken it.
    """

    helper: HelperProcess
    options: dict[str, Any] = field(default_factory=dict)
    job: HelperJob | None = None

    @classmethod
    def start(cls, options: Mapping[str, Any], build: bool = True) -> EarlyBuild | None:
        """Fork the helper and, with ``build``, send it the clipart and mesh of ``options``;
        ``None`` where no helper can be had (:meth:`HelperProcess.fork`)."""
        helper = HelperProcess.fork()
        if helper is None:
            return None
        early = cls(helper, {name: options.get(name) for name in SPEC_OPTIONS})
        if build:
            try:
                early.job = helper.submit(build_clipart_and_mesh, early.options)
            except HelperLost:
                pass
        return early

    def take(self, spec: ClipartSpec) -> tuple[Clipart, Mesh] | None:
        """The clipart and mesh built early, if built from ``spec``; else (or a second time, or the
        helper was lost) ``None``.

        Raises
        ------
        InputError, MeshError
            What loading or meshing raised (a bad clipart fails here, as it would in the run).
        """
        job, self.job = self.job, None
        if job is None or ClipartSpec.from_options(self.options) != spec:
            return None  # (a build of other options is received, and dropped, by the next job)
        try:
            built: tuple[Clipart, Mesh] | None = job.result()
        except HelperLost:
            return None
        log.info("clipart and mesh built in the helper process (pid %d)", self.helper.pid)
        return built

    def close(self) -> None:
        """End the helper."""
        self.helper.close()
