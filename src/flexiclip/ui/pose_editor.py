"""The pose editor's state: key times, moved keypoints, and the keyframes file.

A key pose is stored as offsets ``{keypoint index: (dx, dy)}`` from the rest rig in
canvas pixels, exactly as the ``offsets`` of a keyframes file
(:mod:`flexiclip.guidance.keyframes`), so editing the rig's rest positions keeps
the poses meaningful. Clicks work in two steps: the first click on the preview
picks the nearest keypoint, the second sets where it goes at the current key time.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexiclip.guidance.keyframes import load_keyframes
from flexiclip.ui.rig_edits import nearest_keypoint


def key_time(t: float) -> float:
    """Key times are kept to 3 decimals in [0, 1] (so a slider value names one key)."""
    return round(min(1.0, max(0.0, float(t))), 3)


@dataclass
class PoseEditor:
    """Key poses over a rig with rest keypoints ``rest`` ``(M, 2)`` on a ``size`` canvas.

    Attributes
    ----------
    rest : np.ndarray
        ``(M, 2)`` rest keypoints, canvas px.
    size : int
        Canvas side the coordinates refer to (written as the file's ``size``).
    keys : dict[float, dict[int, tuple[float, float]]]
        Key time → offsets of the keypoints moved at that time.
    selected : int or None
        Keypoint picked by the last click (the next click moves it).
    loop : bool
        Whether the clip returns to its first pose (written as the file's ``loop``).
    """

    rest: np.ndarray
    size: int
    keys: dict[float, dict[int, tuple[float, float]]] = field(default_factory=dict)
    selected: int | None = None
    loop: bool = True

    def pose(self, t: float) -> np.ndarray:
        """``(M, 2)`` keypoints of the key at ``t`` (the rest pose where there is none)."""
        pose = np.array(self.rest, dtype=np.float64)
        for i, (dx, dy) in self.keys.get(key_time(t), {}).items():
            pose[i] += (dx, dy)
        return pose

    def click(self, t: float, xy: tuple[float, float]) -> str:
        """Handle a click at canvas point ``xy`` with the timeline at ``t``; returns a status line."""
        t = key_time(t)
        if self.selected is None:
            picked = nearest_keypoint(self.pose(t), xy)
            if picked is None:
                return "no keypoint there: click on a keypoint (a numbered dot) first"
            self.selected = picked
            return f"keypoint {picked} picked: click where it goes at t = {t:g}"
        i, self.selected = self.selected, None
        offsets = self.keys.setdefault(t, {})
        offsets[i] = (float(xy[0] - self.rest[i, 0]), float(xy[1] - self.rest[i, 1]))
        return f"t = {t:g}: keypoint {i} moved to ({xy[0]:.0f}, {xy[1]:.0f})"

    def delete_key(self, t: float) -> str:
        t = key_time(t)
        self.selected = None
        if self.keys.pop(t, None) is None:
            return f"no key pose at t = {t:g}"
        return f"key pose at t = {t:g} deleted"

    def rows(self) -> list[list[object]]:
        """One row per key pose the run uses, ``[t, "i: (dx, dy), ..."]``, sorted by time (for a
        table): exactly the poses :meth:`save` writes, the loop's rest start included."""
        rows: list[list[object]] = [
            [t, ", ".join(f"{i}: ({dx:+.0f}, {dy:+.0f})" for i, (dx, dy) in sorted(off.items())) or "rest"]
            for t, off in sorted(self.keys.items())]
        if self.keys and self._rest_start():
            rows.insert(0, [0.0, "rest (the loop starts and ends here)"])
        return rows

    def _rest_start(self) -> bool:
        """Whether a looping clip starts from the rest pose that no key sets at t = 0."""
        return self.loop and 0.0 not in self.keys

    def to_keyframes(self) -> dict:
        """The keyframes-file dictionary; a looping clip gets the rest pose at t = 0 when no key is
        there (shown by :meth:`rows` too)."""
        frames: list[dict[str, Any]] = [{"t": t, "offsets": {str(i): [dx, dy] for i, (dx, dy) in sorted(off.items())}}
                                        for t, off in sorted(self.keys.items())]
        if self._rest_start():
            frames.insert(0, {"t": 0.0, "offsets": {}})
        return {"format": "flexiclip-keyframes", "version": 1, "size": int(self.size), "loop": bool(self.loop),
                "keyframes": frames}

    def save(self, path: Path) -> Path:
        Path(path).write_text(json.dumps(self.to_keyframes(), indent=1), encoding="utf-8")
        return Path(path)

    def load(self, path: Path) -> str:
        """Replace the keys by those of a keyframes file (validated by the run's own reader)."""
        times, poses, loop = load_keyframes(Path(path), np.asarray(self.rest, dtype=np.float64), self.size)
        keys: dict[float, dict[int, tuple[float, float]]] = {}
        for t, pose in zip(times, poses):
            d = pose - self.rest
            moved = np.flatnonzero(np.abs(d).max(axis=1) > 1e-6)
            keys[key_time(t)] = {int(i): (float(d[i, 0]), float(d[i, 1])) for i in moved}
        self.keys, self.loop, self.selected = keys, loop, None
        return f"loaded {len(keys)} key poses from {Path(path).name}"

    def drop_keypoint(self, index: int) -> None:
        """Forget keypoint ``index`` in every key and shift higher indices (after a rig removal)."""
        self.keys = {t: {(i - 1 if i > index else i): d for i, d in off.items() if i != index}
                     for t, off in self.keys.items()}
        self.selected = None
