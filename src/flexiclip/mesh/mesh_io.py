"""Saving and loading a :class:`~flexiclip.mesh.mesh.Mesh` as ``.npz``."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from flexiclip.errors import InputError
from flexiclip.io_utils import atomic_write
from flexiclip.mesh.mesh import Mesh

#: Array keys of a mesh file and the dtype each is stored with.
MESH_KEYS: dict[str, type] = {
    "vertices": np.float64,
    "faces": np.int64,
    "keypoint_ids": np.int64,
    "handle_vertex": np.int64,
    "handle_keypoint": np.int64,
    "handle_offset": np.float64,
    "face_layer": np.int64,
    "point_face": np.int64,
    "point_bary": np.float64,
}


def save_mesh_npz(mesh: Mesh, path: Path) -> None:
    """Write ``mesh`` to ``path`` (compressed ``.npz``, no pickled objects).

    Keys: ``vertices`` ``(V, 2)``, ``faces`` ``(F, 3)``, ``keypoint_ids`` ``(M,)``,
    ``handle_vertex`` ``(C,)``, ``handle_keypoint`` ``(C,)``, ``handle_offset``
    ``(C, 2)``, ``face_layer`` ``(F,)``, ``layer_names`` ``(L,)`` unicode,
    ``point_face`` ``(P,)``, ``point_bary`` ``(P, 3)``. The file is written
    atomically (a temporary file renamed over ``path``).
    """
    arrays: dict[str, np.ndarray] = {key: np.asarray(getattr(mesh, key), dtype=dtype)
                                     for key, dtype in MESH_KEYS.items()}
    names = [str(n) for n in mesh.layer_names]
    arrays["layer_names"] = np.array(names, dtype=f"<U{max([1, *map(len, names)])}")
    arrays["handle_parent"] = mesh.parents()

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)  # type: ignore[arg-type]  # numpy's stub types **kwds as allow_pickle too

    atomic_write(Path(path), write)


def load_mesh_npz(path: Path) -> Mesh:
    """Read a mesh written by :func:`save_mesh_npz` (``allow_pickle=False``).

    Raises
    ------
    InputError
        If the file is missing, not an ``.npz`` archive, or lacks a key.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"mesh file {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in [*MESH_KEYS, "layer_names"] if k not in data.files]
            if missing:
                raise InputError(f"mesh file {path.name} lacks the keys {', '.join(missing)}; re-run prepare")
            arrays: dict[str, np.ndarray] = {key: np.asarray(data[key], dtype=dtype)
                                             for key, dtype in MESH_KEYS.items()}
            names = [str(n) for n in data["layer_names"].tolist()]
            parent = np.asarray(data["handle_parent"], dtype=np.int64) if "handle_parent" in data.files else None
    except (zipfile.BadZipFile, OSError, ValueError) as exc:
        raise InputError(f"mesh file {path.name} is not a readable .npz archive ({type(exc).__name__})") from None
    return Mesh(
        vertices=arrays["vertices"].reshape(-1, 2),
        faces=arrays["faces"].reshape(-1, 3),
        keypoint_ids=arrays["keypoint_ids"].reshape(-1),
        handle_vertex=arrays["handle_vertex"].reshape(-1),
        handle_keypoint=arrays["handle_keypoint"].reshape(-1),
        handle_offset=arrays["handle_offset"].reshape(-1, 2),
        face_layer=arrays["face_layer"].reshape(-1),
        layer_names=names,
        point_face=arrays["point_face"].reshape(-1),
        point_bary=arrays["point_bary"].reshape(-1, 3),
        **({} if parent is None else {"handle_parent": parent.reshape(-1, 2)}),
    )
