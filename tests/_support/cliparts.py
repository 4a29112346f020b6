"""The test cliparts: the project's own and, when present, the AniClipart samples.

The test cliparts are the project's own (``pip.svg`` and
``src/flexiclip/examples/cliparts/*.svg``, each with a ``rig.json``), plus the
AniClipart samples of ``../shared/cliparts`` as extra data when that folder exists.
Tests parametrized over :data:`CLIPARTS` therefore run in a fresh clone.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "src" / "flexiclip" / "examples"
SHARED_CLIPARTS = REPO.parent / "shared" / "cliparts"
#: The paint test set: SVG files that use gradients, filters, masks, clip paths, CSS, images.
PAINT = REPO / "tests" / "data" / "paint"
SHARED_NAMES = ["bat2", "dolphin2", "man_dance", "man_jump", "man_rap", "woman_wave"]
_SHADED = re.compile(r"<(linearGradient|radialGradient|filter|mask|pattern|clipPath)\b")


def is_shaded(svg: Path) -> bool:
    """Whether an SVG uses paint servers, filters, masks or clip paths."""
    return bool(_SHADED.search(svg.read_text(encoding="utf-8")))


@dataclass(frozen=True)
class ClipartCase:
    """One test clipart: its SVG (256-px canvas) and where its rig comes from.

    Attributes
    ----------
    name : str
        Short name, also the pytest id.
    svg : Path
        The drawing; its rig is discovered beside it.
    rig_file : Path
        ``NAME_rig.json`` (bundled) or ``NAME_keypoint_scaled.svg`` (AniClipart).
    source : str
        ``"bundled"`` or ``"shared"``.
    """

    name: str
    svg: Path
    rig_file: Path
    source: str

    @property
    def rig_source(self) -> str:
        """The ``Rig.source`` loading this clipart gives: ``"json"`` or ``"aniclipart"``."""
        return "json" if self.source == "bundled" else "aniclipart"

    @property
    def shaded(self) -> bool:
        """Whether the SVG uses paint servers, filters, masks or clip paths."""
        return is_shaded(self.svg)

    @property
    def layered(self) -> bool:
        """Whether its rig has layers."""
        if self.source == "bundled":
            return bool(json.loads(self.rig_file.read_text(encoding="utf-8")).get("layers"))
        return (self.svg.parent / f"{self.name}_layer.json").is_file()

    def __str__(self) -> str:
        return self.name


def bundled_cliparts() -> list[ClipartCase]:
    """Pip and every ``examples/cliparts/NAME.svg`` with ``NAME_rig.json`` beside it."""
    svgs = [EXAMPLES / "pip.svg", *sorted((EXAMPLES / "cliparts").glob("*.svg"))]
    return [ClipartCase(p.stem, p, p.with_name(f"{p.stem}_rig.json"), "bundled") for p in svgs]


def shared_clipart_cases() -> list[ClipartCase]:
    """The AniClipart samples of ``../shared/cliparts`` (256-px ``_scaled`` files), if present."""
    if not SHARED_CLIPARTS.is_dir():
        return []
    return [
        ClipartCase(n, SHARED_CLIPARTS / n / f"{n}_scaled.svg", SHARED_CLIPARTS / n / f"{n}_keypoint_scaled.svg", "shared")
        for n in SHARED_NAMES
        if (SHARED_CLIPARTS / n / f"{n}_scaled.svg").is_file()
    ]


#: Every test clipart: bundled first, then the shared ones when ``../shared`` exists.
CLIPARTS: list[ClipartCase] = bundled_cliparts() + shared_clipart_cases()
BUNDLED: dict[str, ClipartCase] = {c.name: c for c in bundled_cliparts()}
#: Every SVG drawing of the tests (the shared samples at both resolutions), for texture checks.
SVG_FILES: list[Path] = [c.svg for c in CLIPARTS] + [
    SHARED_CLIPARTS / c.name / f"{c.name}.svg" for c in shared_clipart_cases()
]


def write_aniclipart_copy(case: ClipartCase, folder: Path) -> Path:
    """Write ``case`` in AniClipart's file format into ``folder``; returns ``NAME_scaled.svg``.

    From a bundled clipart and its ``rig.json``: ``NAME_scaled.svg`` (the drawing,
    256 px), ``NAME.svg`` (the same at 512 px), ``NAME_keypoint_scaled.svg`` and
    ``NAME_keypoint.svg`` (one ``<circle>`` per keypoint), ``NAME_skeleton.txt``
    (0-based edges) and, for layered rigs, ``NAME_layer.json`` (1-based indices).
    A shared case is already in that format: its own ``NAME_scaled.svg`` is returned.
    """
    if case.source == "shared":
        return case.svg
    folder.mkdir(parents=True, exist_ok=True)
    rig = json.loads(case.rig_file.read_text(encoding="utf-8"))
    scale = 256.0 / rig["size"]
    name, text = case.name, case.svg.read_text(encoding="utf-8")
    (folder / f"{name}_scaled.svg").write_text(text, encoding="utf-8")
    body = text[text.index(">", text.index("<svg")) + 1 : text.rindex("</svg>")]
    (folder / f"{name}.svg").write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 512 512" width="512px" height="512px">'
        f'<g transform="scale(2)">{body}</g></svg>', encoding="utf-8")
    for suffix, factor in (("_keypoint_scaled", 1.0), ("_keypoint", 2.0)):
        side = 256 * factor
        circles = "\n".join(
            f'<circle fill="red" cx="{x * scale * factor!r}" cy="{y * scale * factor!r}" r="3.2"/>'
            for x, y in rig["keypoints"]
        )
        (folder / f"{name}{suffix}.svg").write_text(
            f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {side} {side}">\n{circles}\n</svg>\n', encoding="utf-8")
    (folder / f"{name}_skeleton.txt").write_text("".join(f"{i} {j}\n" for i, j in rig["edges"]), encoding="utf-8")
    if rig.get("layers"):
        layers = [{"path_index": [s + 1 for s in la["shape_ids"]], "layer": la["name"],
                   "control_index": [k + 1 for k in la["keypoint_ids"]]} for la in rig["layers"]]
        (folder / f"{name}_layer.json").write_text(json.dumps(layers, indent=2), encoding="utf-8")
    return folder / f"{name}_scaled.svg"


def repo_svgs() -> list[Path]:
    """Every SVG clipart of the repository (examples, later cliparts) and the paint test set."""
    found = sorted(EXAMPLES.glob("**/*.svg")) + sorted(PAINT.glob("*.svg"))
    return [p for p in found if "_keypoint" not in p.name]


def skeleton_components(num_keypoints: int, edges: np.ndarray) -> int:
    """Connected components of a skeleton: ``num_keypoints`` nodes, ``(E, 2)`` edges (1: connected)."""
    g = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(num_keypoints, num_keypoints))
    return int(connected_components(g, directed=False)[0])
