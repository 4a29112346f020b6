"""Running animations for the web app: one at a time per server, with progress and Cancel.

Gradio's queue lets one ``animate`` event run at a time (the others wait and the page
shows their place); :class:`Runner` also holds a lock, so a run that is still
finishing its step after a Cancel never overlaps the next one.
"""

from __future__ import annotations

import logging
import shutil
import threading
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from flexiclip.errors import FlexiClipError, InputError
from flexiclip.io_utils import inside

log = logging.getLogger(__name__)

#: Limits of the page's run options (a shared server should not take a 4K, 10 000-step job).
LIMITS = {"frames": (2, 64), "size": (32, 512), "steps": (0, 2000)}

#: ``report(text, fraction or None)``: progress for the page.
Report = Callable[[str, "float | None"], None]


class RunCancelled(FlexiClipError):
    """The user pressed Cancel; the partial run folder is kept."""


@dataclass
class RunRequest:
    """One animation job.

    Attributes
    ----------
    clipart : Path
        Clipart file (inside the session folder, or a bundled example).
    out : Path
        Run folder to write (inside the session folder).
    frames, size, steps, seed : int
        As ``flexiclip animate``.
    rig : Path or None
        rig.json to use (the page's edited rig); None: beside the clipart, else automatic.
    keyframes : Path or None
        Keyframes file (built-in motion or key poses): keyframes guidance.
    prompt, model : str
        Text prompt and text-to-video model (SDS guidance when ``keyframes`` is None).
    """

    clipart: Path
    out: Path
    frames: int = 24
    size: int = 256
    steps: int = 300
    seed: int = 0
    rig: Path | None = None
    keyframes: Path | None = None
    prompt: str = ""
    model: str = ""


@dataclass
class RunFiles:
    """What a finished run offers the page (None where the run wrote no such file)."""

    folder: Path
    zip: Path
    gif: Path
    mp4: Path | None
    svg: Path | None
    lottie: Path | None
    contact_sheet: Path | None

    def downloads(self) -> list[str]:
        return [str(p) for p in (self.zip, self.gif, self.mp4, self.svg, self.lottie) if p is not None]


def check_limits(frames: int, size: int, steps: int) -> tuple[int, int, int]:
    """Integers within :data:`LIMITS`, else :class:`InputError`."""
    values = {}
    for name, value in (("frames", frames), ("size", size), ("steps", steps)):
        lo, hi = LIMITS[name]
        try:
            v = int(value)
        except (TypeError, ValueError):
            raise InputError(f"{name} must be a whole number, got {value!r}") from None
        if v != value and not (isinstance(value, float) and value.is_integer()):
            raise InputError(f"{name} must be a whole number, got {value!r}")
        if not lo <= v <= hi:
            raise InputError(f"{name} must be between {lo} and {hi} here, got {v}")
        values[name] = v
    return values["frames"], values["size"], values["steps"]


def zip_folder(folder: Path, dest: Path) -> Path:
    """Zip every file of ``folder`` as ``<folder name>/...`` into ``dest``."""
    tmp = dest.with_name(f".{dest.name}.tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(folder.rglob("*")):
            if path.is_file() and not path.name.startswith("."):
                zf.write(path, Path(folder.name) / path.relative_to(folder))
    tmp.replace(dest)
    return dest


class Runner:
    """Runs :func:`flexiclip.api.animate` for the page, one job at a time."""

    def __init__(self) -> None:
        self._lock = threading.Lock()

    def run(self, req: RunRequest, cancel: threading.Event, report: Report) -> RunFiles:
        """Build the config, optimise with progress and Cancel, zip the run folder.

        Raises
        ------
        FlexiClipError
            Bad input (same message as the CLI), a missing model, divergence, or
            :class:`RunCancelled`.
        """
        from flexiclip.api import animate
        from flexiclip.train.config import RunConfig

        frames, size, steps = check_limits(req.frames, req.size, req.steps)
        cfg = RunConfig.from_options({
            "clipart": req.clipart, "prompt": req.prompt, "out": req.out, "size": size, "frames": frames,
            "seed": int(req.seed), "guidance": "keyframes" if req.keyframes else "sds", "rig": req.rig,
            "keyframes": req.keyframes, "model": req.model or None, "steps": steps})
        cfg.validate()  # before waiting for the previous run
        report("waiting for the previous run to finish", None)
        with self._lock:
            cancel.clear()
            report("preparing: loading the clipart, meshing, building the prior", 0.0)

            spent: list[float] = []

            def on_step(step: int, total: int, record: dict[str, float]) -> None:
                spent.append(float(record.get("seconds", 0.0)))
                eta = sum(spent) / len(spent) * (total - step)
                report(f"step {step}/{total} · loss {record.get('total', float('nan')):.4g} · ETA {eta:.0f} s",
                       step / max(total, 1))
                if cancel.is_set():
                    raise RunCancelled(f"run cancelled at step {step}/{total}; the partial run folder is kept")

            result = animate(cfg, callback=on_step)
            report("writing the zip", 1.0)
        out = Path(req.out)
        if req.keyframes is not None and not (out / "keyframes.json").exists():
            shutil.copyfile(req.keyframes, inside(out, "keyframes.json"))
        log.info("run %s: %d steps in %.1f s", out.name, result.steps_run, result.seconds)
        present = lambda name: (out / name) if (out / name).is_file() else None  # noqa: E731
        return RunFiles(folder=out, zip=zip_folder(out, out.with_suffix(".zip")), gif=out / "animation.gif",
                        mp4=present("animation.mp4"), svg=present("animation.svg"),
                        lottie=present("animation.json"), contact_sheet=present("contact_sheet.png"))
