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

from flexiclip.errors import FlexiClipError
from flexiclip.io_utils import inside
from flexiclip.runs import layout
from flexiclip.ui.limits import MAX_SEED, whole_number

log = logging.getLogger(__name__)

#: Limits of the page's run options (a shared server should not take a 4K, 10 000-step job).
LIMITS = {"frames": (2, 64), "size": (32, 512), "steps": (0, 2000), "fps": (1, 60)}
#: What the page's run options start at (:class:`RunRequest`'s defaults too).
DEFAULTS = {"frames": 24, "size": 256, "steps": 300, "fps": 10}

#: ``report(text, fraction or None)``: progress for the page.
Report = Callable[[str, "float | None"], None]


class RunCancelled(FlexiClipError):
    """The user pressed Cancel; the partial run folder is removed."""


@dataclass
class RunRequest:
    """One animation job.

    Attributes
    ----------
    clipart : Path
        Clipart file (inside the session folder, or a bundled example).
    out : Path
        Run folder to write (inside the session folder).
    frames, size, steps, seed, fps : int
        As ``flexiclip animate``.
    rig : Path or None
        rig.json to use (the page's edited rig); None: beside the clipart, else automatic.
    keyframes : Path or None
        Keyframes file (built-in motion or key poses): keyframes guidance.
    prompt, model : str
        Text prompt and text-to-video model (SDS guidance when ``keyframes`` and ``motion`` are None).
    motion, motion_range : str or None
        ``--motion`` (a bundled clip's name or a motion file / OpenPose folder of the session)
        and ``--motion-range``.
    background : str
        ``--background`` of the GIF and MP4 (:mod:`flexiclip.export.background`).
    fit : bool
        ``--fit``: the canvas cropped and scaled to the clip's extent.
    spritesheet, telegram : bool
        Also write the sprite sheet (``flexiclip export --spritesheet``) and the stickers
        (``--telegram``: ``animation.tgs`` for vector runs, ``animation_sticker.webm``).
    """

    clipart: Path
    out: Path
    frames: int = DEFAULTS["frames"]
    size: int = DEFAULTS["size"]
    steps: int = DEFAULTS["steps"]
    seed: int = 0
    fps: int = DEFAULTS["fps"]
    rig: Path | None = None
    keyframes: Path | None = None
    prompt: str = ""
    model: str = ""
    motion: str | None = None
    motion_range: str | None = None
    background: str = "transparent"
    fit: bool = False
    spritesheet: bool = False
    telegram: bool = False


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
    checkpoint: Path | None = None
    webp: Path | None = None
    sheet: tuple[Path, ...] = ()
    stickers: tuple[Path, ...] = ()
    note: str = ""

    def files(self) -> list[Path]:
        """Every file the run offers (the zip first; the contact sheet last)."""
        return [p for p in (self.zip, self.gif, self.mp4, self.svg, self.lottie, self.webp, *self.sheet,
                            *self.stickers, self.checkpoint, self.contact_sheet) if p is not None]

    def downloads(self) -> list[Path]:
        """The run zip, the animations (GIF, MP4, SVG, Lottie, WebP, sprite sheet, stickers), then the
        (optional) checkpoint."""
        return [p for p in self.files() if p != self.contact_sheet]


def check_limits(frames: object, size: object, steps: object, seed: object = 0) -> tuple[int, int, int]:
    """Integers within :data:`LIMITS` (the page's numbers may come as floats), else :class:`InputError`;
    ``seed`` must be a whole number in ``[0, 2³² - 1]``."""
    whole_number("seed", seed, 0, MAX_SEED)
    lo_hi = [LIMITS[name] for name in ("frames", "size", "steps")]
    f, sz, st = (whole_number(name, value, *lo_hi[i])
                 for i, (name, value) in enumerate((("frames", frames), ("size", size), ("steps", steps))))
    return f, sz, st


def portable_config(out: Path) -> None:
    """Rewrite ``out/config.yaml`` so it names files of the run folder only (no server path):
    the clipart copied in beside it, ``rig.json`` and ``keyframes.json`` of the run, no model folder."""
    from flexiclip.train.config_io import load_config, save_config

    cfg = load_config(out / layout.CONFIG)
    clipart = Path(cfg.clipart)
    if clipart.is_file():
        shutil.copyfile(clipart, inside(out, clipart.name))
    cfg.clipart, cfg.out = clipart.name, "."
    cfg.rig = layout.RIG if (out / layout.RIG).is_file() else None
    cfg.keyframes = layout.KEYFRAMES if (out / layout.KEYFRAMES).is_file() else None
    cfg.keypoints = cfg.skeleton = cfg.layers = cfg.target = None
    if cfg.motion and cfg.keyframes:  # a motion file or clip: the key poses it gave are the run's keyframes.json
        cfg.motion = cfg.motion_range = cfg.motion_retarget = None
        cfg.guidance = "keyframes"
    if cfg.model and Path(cfg.model).is_absolute():
        cfg.model = Path(cfg.model).name
    save_config(cfg, out / layout.CONFIG)


def zip_folder(folder: Path, dest: Path, skip: tuple[str, ...] = (layout.CHECKPOINT,)) -> Path:
    """Zip every file of ``folder`` as ``<folder name>/...`` into ``dest`` (not the names in ``skip``)."""
    tmp = dest.with_name(f".{dest.name}.tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(folder.rglob("*")):
            if path.is_file() and not path.name.startswith(".") and path.relative_to(folder).as_posix() not in skip:
                zf.write(path, Path(folder.name) / path.relative_to(folder))
    tmp.replace(dest)
    return dest


class Runner:
    """Runs :func:`flexiclip.api.animate` for the page, one job at a time."""

    def __init__(self) -> None:
        self._lock = threading.Lock()

    def run(self, req: RunRequest, cancel: threading.Event, report: Report) -> RunFiles:
        """Build the config, optimise with progress and Cancel, zip the run folder.

        A run that does not finish (cancelled, failed) leaves no folder behind.

        ``cancel`` is only read: set before the run gets the lock, it cancels the run before it
        starts; set during it, after the current step (whoever starts a run clears it).

        Raises
        ------
        FlexiClipError
            Bad input (same message as the CLI), a missing model, divergence, or
            :class:`RunCancelled`.
        """
        from flexiclip.api import animate
        from flexiclip.train.config import RunConfig

        frames, size, steps = check_limits(req.frames, req.size, req.steps, req.seed)
        cfg = RunConfig.from_options({
            "clipart": req.clipart, "prompt": req.prompt, "out": req.out, "size": size, "frames": frames,
            "fps": whole_number("fps", req.fps, *LIMITS["fps"]),
            "seed": int(req.seed), "guidance": "keyframes" if req.keyframes else "sds", "rig": req.rig,
            "keyframes": req.keyframes, "model": req.model or None, "steps": steps, "motion": req.motion,
            "motion_range": req.motion_range, "background": req.background, "fit": bool(req.fit)})
        cfg.validate()  # before waiting for the previous run
        report("queued: waiting for the previous run to finish", None)
        out = Path(req.out)
        with self._lock:
            if cancel.is_set():  # Cancel pressed while it waited
                raise RunCancelled(f"{out.name} cancelled before it started")
            report("running: preparing (loading the clipart, meshing, building the prior)", 0.0)
            spent: list[float] = []

            def on_step(step: int, total: int, record: dict[str, float]) -> None:
                spent.append(float(record.get("seconds", 0.0)))
                eta = sum(spent) / len(spent) * (total - step)
                report(f"running: step {step} of at most {total} · loss {record.get('total', float('nan')):.4g} · "
                       f"ETA {eta:.0f} s or less", step / max(total, 1))
                if cancel.is_set():
                    raise RunCancelled(f"{out.name} cancelled at step {step}/{total}; its folder was removed")

            try:
                result = animate(cfg, callback=on_step)
                report("running: writing the zip", 1.0)
                if req.keyframes is not None and not (out / layout.KEYFRAMES).exists():
                    shutil.copyfile(req.keyframes, inside(out, layout.KEYFRAMES))
                extras = _extras(out, req)
                portable_config(out)
                zipped = zip_folder(out, out.with_suffix(".zip"))
            except BaseException:
                shutil.rmtree(out, ignore_errors=True)
                out.with_suffix(".zip").unlink(missing_ok=True)
                raise
        log.info("run %s: %d steps in %.1f s", out.name, result.steps_run, result.seconds)
        present = lambda name: (out / name) if (out / name).is_file() else None  # noqa: E731
        return RunFiles(folder=out, zip=zipped, gif=out / "animation.gif",
                        mp4=present("animation.mp4"), svg=present("animation.svg"),
                        lottie=present("animation.json"), contact_sheet=present(layout.CONTACT_SHEET),
                        checkpoint=present(layout.CHECKPOINT), webp=present(layout.ANIMATION_FILES["webp"]),
                        sheet=extras[0], stickers=extras[1])


def _extras(out: Path, req: RunRequest) -> tuple[tuple[Path, ...], tuple[Path, ...]]:
    """The sprite sheet's and the stickers' files of a finished run, as ``flexiclip export`` writes them."""
    from flexiclip.runs.extras import run_spritesheet, run_telegram

    sheet: tuple[Path, ...] = ()
    if req.spritesheet:
        written = run_spritesheet(out)
        sheet = (written.atlas, written.json, written.godot)
    stickers = tuple(run_telegram(out)[0]) if req.telegram else ()
    return sheet, stickers
