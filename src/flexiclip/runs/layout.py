"""The names of a run folder, and which of its files are FlexiClip's.

A run folder holds what ``flexiclip animate`` writes (:data:`RUN_OUTPUTS`, plus
any ``animation.*`` / ``animation_*.*`` export), what is derived from its frames
afterwards (:data:`DERIVED_OUTPUTS`: ``metrics.json``), and possibly files a user
put there (notes, prepare's ``mesh.png``, ...). ``trajectories.json`` is what
makes a folder a finished run (:func:`is_run_dir`); any of :data:`RUN_MARKERS`
means a run was at least started there.
"""

from __future__ import annotations

import fnmatch
import os
from pathlib import Path

from flexiclip.errors import InputError

CONFIG = "config.yaml"
LOG = "log.jsonl"
CHECKPOINT = "checkpoint.pt"
RIG = "rig.json"
MESH = "mesh.npz"
MESHES = "meshes.npz"
TRAJECTORIES = "trajectories.json"
TRAJECTORY_PLOT = "trajectories.png"
REST = "rest.png"
CONTACT_SHEET = "contact_sheet.png"
KEYFRAMES = "keyframes.json"
RETARGET = "retarget.json"
FRAMES = "frames"
METRICS = "metrics.json"
MESH_PREVIEW = "mesh.png"

#: Export kind (``write_exports``'s ``kinds`` and ``hq``) → its animation file.
ANIMATION_FILES: dict[str, str] = {
    "gif": "animation.gif", "mp4": "animation.mp4", "svg": "animation.svg", "hq": "animation_hq.mp4",
    "lottie": "animation.json", "webp": "animation.webp",
}

#: Files and folders ``flexiclip animate`` writes into a run folder.
RUN_OUTPUTS: tuple[str, ...] = (
    CONFIG, LOG, CHECKPOINT, RIG, MESH, MESHES, TRAJECTORIES, TRAJECTORY_PLOT, REST, CONTACT_SHEET, KEYFRAMES,
    RETARGET, FRAMES,
)
#: Name patterns of the exported animations (GIF, MP4, SVG, HQ MP4, Lottie, ...).
ANIMATION_PATTERNS: tuple[str, ...] = ("animation.*", "animation_*.*")
#: Files computed from a finished run's frames; a run whose frames change drops them.
DERIVED_OUTPUTS: tuple[str, ...] = (METRICS,)
#: Written by ``flexiclip prepare`` too, and rewritten at the end of a run: a fresh
#: run keeps them in place until then (its ``--rig`` may be the prepared rig.json).
PREPARED_OUTPUTS: tuple[str, ...] = (RIG, MESH)
#: Leftovers of an atomic write that was killed (see :func:`flexiclip.io_utils.atomic_write`).
ATOMIC_LEFTOVER = ".*.tmp-*"
#: Files whose presence means a run was started in the folder.
RUN_MARKERS: tuple[str, ...] = (CONFIG, CHECKPOINT, TRAJECTORIES)


def is_run_output(name: str) -> bool:
    """Whether a top-level entry ``name`` of a run folder is FlexiClip's (not a user's)."""
    return (name in RUN_OUTPUTS or name in DERIVED_OUTPUTS
            or any(fnmatch.fnmatchcase(name, p) for p in (*ANIMATION_PATTERNS, ATOMIC_LEFTOVER)))


def run_marker(folder: str | os.PathLike[str]) -> str | None:
    """The first of :data:`RUN_MARKERS` in ``folder``, or None when no run was started there."""
    return next((m for m in RUN_MARKERS if (Path(folder) / m).exists()), None)


def is_run_dir(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a finished FlexiClip run folder (a folder with ``trajectories.json``)."""
    p = Path(path)
    return p.is_dir() and (p / TRAJECTORIES).is_file()


def require_run_dir(path: str | os.PathLike[str]) -> Path:
    """Return ``path`` as a ``Path`` if it is a run folder, else raise.

    Parameters
    ----------
    path : str or PathLike

    Returns
    -------
    Path

    Raises
    ------
    flexiclip.errors.InputError
        ``"<path> is not a FlexiClip run folder (missing trajectories.json)"``.
    """
    p = Path(path)
    if not is_run_dir(p):
        raise InputError(
            f"{p} is not a FlexiClip run folder (missing {TRAJECTORIES});"
            " pass the --out folder of `flexiclip animate`"
        )
    return p
