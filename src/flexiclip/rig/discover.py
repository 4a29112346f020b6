"""Finding rig files that sit beside a clipart (AniClipart naming, or ``rig.json``)."""

from __future__ import annotations

from pathlib import Path

SCALED_SUFFIX = "_scaled"


def clipart_base_name(clipart_path: Path) -> tuple[str, bool]:
    """``(NAME, scaled)`` for ``NAME.svg`` → ``(NAME, False)``, ``NAME_scaled.svg`` → ``(NAME, True)``."""
    stem = Path(clipart_path).stem
    if stem.endswith(SCALED_SUFFIX) and len(stem) > len(SCALED_SUFFIX):
        return stem[: -len(SCALED_SUFFIX)], True
    return stem, False


def discover_rig_files(clipart_path: Path) -> dict[str, Path]:
    """Rig files beside ``clipart_path`` that follow the naming conventions.

    For a clipart ``NAME.svg`` or ``NAME_scaled.svg`` (any extension, e.g. a
    ``NAME.png``), in the clipart's folder:

    * ``"keypoints"``: ``NAME_keypoint_scaled.svg`` or ``NAME_keypoint.svg``,
      preferring the one of the clipart file's own resolution (``_scaled``
      with ``_scaled``); the other one is used when only it exists.
    * ``"skeleton"``: ``NAME_skeleton.txt``.
    * ``"layers"``: ``NAME_layer.json``.
    * ``"rig_json"``: ``STEM_rig.json`` or ``STEM.rig.json`` where ``STEM`` is
      the file stem (``NAME_scaled`` included) and then ``NAME``.

    Parameters
    ----------
    clipart_path : Path
        The clipart file (it need not exist; only its folder is searched).

    Returns
    -------
    dict[str, Path]
        Only the keys whose file exists.
    """
    clipart_path = Path(clipart_path)
    folder = clipart_path.parent
    stem = clipart_path.stem
    base, scaled = clipart_base_name(clipart_path)
    found: dict[str, Path] = {}

    keypoint_names = [f"{base}_keypoint_scaled.svg", f"{base}_keypoint.svg"]
    if not scaled:
        keypoint_names.reverse()
    candidates: dict[str, list[str]] = {
        "keypoints": keypoint_names,
        "skeleton": _unique([f"{stem}_skeleton.txt", f"{base}_skeleton.txt"]),
        "layers": _unique([f"{stem}_layer.json", f"{base}_layer.json"]),
        "rig_json": _unique([f"{stem}_rig.json", f"{stem}.rig.json", f"{base}_rig.json", f"{base}.rig.json"]),
    }
    for key, names in candidates.items():
        for n in names:
            p = folder / n
            if p.is_file():
                found[key] = p
                break
    return found


def _unique(names: list[str]) -> list[str]:
    """``names`` without repeats, order kept."""
    return list(dict.fromkeys(names))
