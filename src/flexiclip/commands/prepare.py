"""``flexiclip prepare``: load a clipart, rig and mesh it, write rig.json / mesh.npz / mesh.png."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

from flexiclip.clipart.clipart import Clipart
from flexiclip.clipart.load import load
from flexiclip.export.mesh_preview import write_mesh_preview
from flexiclip.io_utils import atomic_write, inside
from flexiclip.mesh.build_mesh import MeshConfig, build_mesh
from flexiclip.mesh.mesh import Mesh
from flexiclip.mesh.mesh_io import save_mesh_npz
from flexiclip.rig.body import Body
from flexiclip.rig.body_labels import body_of, label_rig
from flexiclip.rig.rig_json import save_rig_json
from flexiclip.svg.svg_security import DEFAULT_MAX_SVG_BYTES

log = logging.getLogger(__name__)


@dataclass
class PrepareResult:
    """What ``prepare`` produced."""

    clipart: Clipart
    mesh: Mesh
    rig_json: Path
    mesh_npz: Path
    mesh_png: Path
    body: Body


def prepare(
    clipart_path: Path,
    out: Path,
    *,
    size: int = 256,
    keypoints: Path | None = None,
    skeleton: Path | None = None,
    layers: Path | None = None,
    rig: Path | None = None,
    auto_rig: bool = False,
    mesh_config: MeshConfig | None = None,
    max_svg_bytes: int = DEFAULT_MAX_SVG_BYTES,
    max_path_commands: int = 200_000,
) -> PrepareResult:
    """Load ``clipart_path``, build its rig and mesh, and write them into ``out``.

    Everything is computed before anything is written, so bad input leaves an
    existing ``out`` untouched; each file is written atomically. ``rig.json``
    holds the rig's body labels (:func:`flexiclip.rig.body_labels.body_of`),
    which the result's ``body`` also gives.
    """
    clipart = load(
        clipart_path, size=size, keypoints=keypoints, skeleton=skeleton, layers=layers, rig=rig,
        auto_rig_only=auto_rig, max_svg_bytes=max_svg_bytes, max_path_commands=max_path_commands,
    )
    mesh = build_mesh(clipart, mesh_config)
    body = body_of(clipart.rig, clipart.alpha > 0.5, clipart.size)
    labelled = label_rig(clipart.rig, body)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rig_json = inside(out, "rig.json")
    atomic_write(rig_json, lambda p: save_rig_json(labelled, p, clipart.size))
    mesh_npz = inside(out, "mesh.npz")
    atomic_write(mesh_npz, lambda p: save_mesh_npz(mesh, p))
    mesh_png = write_mesh_preview(clipart, mesh, inside(out, "mesh.png"))
    log.info("prepared %s: %d keypoints, %d faces", clipart.name, clipart.rig.num_keypoints, mesh.num_faces)
    return PrepareResult(clipart, mesh, rig_json, mesh_npz, mesh_png, body)
