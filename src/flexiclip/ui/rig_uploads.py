"""The user's own rig: a ``rig.json``, or AniClipart's keypoint SVG + skeleton TXT (+ layer JSON).

Uploaded rig files are sorted by what they are, not by their names: an ``.svg`` is the
keypoint file, a ``.txt`` the skeleton, a ``.json`` either a ``flexiclip-rig`` file or an
AniClipart layer list. :class:`RigChoice` says which rig a load uses and where it came from,
in the words the page shows.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from flexiclip.errors import InputError
from flexiclip.rig.discover import discover_rig_files
from flexiclip.rig.rig import Rig, rig_line

#: File types a rig upload may have.
RIG_EXTENSIONS = (".json", ".svg", ".txt")


@dataclass
class RigChoice:
    """The rig files of one load.

    Attributes
    ----------
    rig_json : Path or None
        A ``flexiclip-rig`` file.
    files : dict[str, Path]
        AniClipart files: ``keypoints`` (SVG), ``skeleton`` (TXT), ``layers`` (JSON).
    origin : str
        Where the rig comes from, for the page ("your upload (...)", "beside the example ...").
    """

    rig_json: Path | None = None
    files: dict[str, Path] = field(default_factory=dict)
    origin: str = ""

    def describe(self, rig: Rig) -> str:
        """The rig line the command line prints (:func:`~flexiclip.rig.rig.rig_line`), in the page's
        words: an uploaded ``rig.json`` is "your upload", not ``--rig FILE``."""
        line = rig_line(rig)
        if self.rig_json is not None:
            line = line.replace("(--rig FILE)", "(your upload)")
        return line


def _kind(path: Path) -> str:
    ext = path.suffix.lower()
    if ext == ".svg":
        return "keypoints"
    if ext == ".txt":
        return "skeleton"
    if ext == ".json":
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputError(f"{path.name}: not JSON ({' '.join(str(exc).split())})") from None
        if isinstance(data, dict) and "keypoints" in data:
            return "rig_json"
        if isinstance(data, list):
            return "layers"
        raise InputError(f"{path.name}: neither a rig.json (an object with keypoints) nor an AniClipart layer "
                         "file (a list of layers)")
    raise InputError(f"{path.name}: unsupported rig file type {ext or '(none)'!r}; supported: "
                     f"{', '.join(RIG_EXTENSIONS)}")


def choose_rig(uploads: list[Path], clipart: Path, bundled: bool) -> RigChoice:
    """Sort uploaded rig files (already imported) into a :class:`RigChoice`.

    With no uploads, the rig files beside ``clipart`` are named as the origin (a bundled
    example's own rig); an uploaded clipart has none beside it (it is alone in the session).

    Raises
    ------
    InputError
        Two files of one kind (two keypoint SVGs, say), a rig.json mixed with AniClipart
        files, a skeleton or layers without the keypoint SVG, or an unreadable JSON.
    """
    if not uploads:
        found = discover_rig_files(clipart) if bundled else {}
        names = ", ".join(p.name for p in found.values())
        return RigChoice(origin=f"the bundled example ({names})" if names else "")
    by_kind: dict[str, Path] = {}
    for path in uploads:
        kind = _kind(path)
        if kind in by_kind:
            raise InputError(f"two rig files of one kind: {by_kind[kind].name} and {path.name}; upload one "
                             "rig.json, or one keypoint SVG with one skeleton TXT (and one layer JSON)")
        by_kind[kind] = path
    names = ", ".join(p.name for p in uploads)
    if "rig_json" in by_kind:
        if len(by_kind) > 1:
            raise InputError("upload either a rig.json or AniClipart rig files (keypoint SVG, skeleton TXT, layer "
                             "JSON), not both")
        return RigChoice(rig_json=by_kind["rig_json"], origin=f"your upload ({names})")
    if "keypoints" not in by_kind:
        raise InputError("an AniClipart rig needs its keypoint SVG (NAME_keypoint.svg) with the skeleton TXT")
    if "skeleton" not in by_kind:
        raise InputError("an AniClipart rig needs its skeleton TXT (NAME_skeleton.txt) with the keypoint SVG")
    return RigChoice(files=by_kind, origin=f"your upload ({names})")


def count_circles(path: Path) -> int:
    """How many ``<circle`` elements a keypoint SVG has (a cheap bound before it is parsed)."""
    return Path(path).read_text(encoding="utf-8", errors="replace").count("<circle")
