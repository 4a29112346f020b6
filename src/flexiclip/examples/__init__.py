"""The example files bundled with the package: Pip (``pip.svg`` with its rig and key
poses) and the cliparts of ``cliparts/`` (each with a ``*_rig.json``)."""

from __future__ import annotations

from pathlib import Path

#: The folder of the bundled example files.
EXAMPLES: Path = Path(__file__).parent


def example_path(name: str) -> Path:
    """Path of a bundled example file (``pip.svg``, ``pip_rig.json``, ``cliparts/dog.svg``, ...).

    Parameters
    ----------
    name : str
        File name relative to :data:`EXAMPLES`.

    Returns
    -------
    Path
        The file's path (not checked for existence).
    """
    return EXAMPLES / name
