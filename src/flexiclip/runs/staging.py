"""Replacing a run folder as a whole, and removing FlexiClip's files of an earlier run.

Which names are FlexiClip's is :mod:`flexiclip.runs.layout`'s to say
(:func:`~flexiclip.runs.layout.is_run_output`); this module acts on them.

``--overwrite`` goes through :func:`staged_replacement`: the new run is written
into a fresh hidden folder beside ``--out`` (``.<name>.tmp-<pid>-XXXX``) and only
when it has finished is it swapped in (the old folder is renamed aside, the new
one renamed into place, the old one removed). Files FlexiClip does not write are
carried over into the new run unchanged; FlexiClip's own files of the old run
all go, so no frame, video or metric of the old run survives beside the new one.
A run interrupted at any point (Ctrl-C, a crash, SIGKILL) leaves the old run as it
was; the hidden folders such a kill leaves are cleaned up by the next run into
the same ``--out`` (:func:`clean_stale_staging`).
"""

from __future__ import annotations

import glob
import logging
import os
import shutil
import tempfile
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from flexiclip.errors import InputError
from flexiclip.runs.layout import DERIVED_OUTPUTS, PREPARED_OUTPUTS, is_run_output

log = logging.getLogger(__name__)


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink(missing_ok=True)


def remove_run_outputs(out: Path, keep: tuple[str, ...] = PREPARED_OUTPUTS) -> list[str]:
    """Delete FlexiClip's files of an earlier run in ``out`` (user files stay); returns their names."""
    out = Path(out)
    if not out.is_dir():
        return []
    gone = sorted(p.name for p in out.iterdir() if is_run_output(p.name) and p.name not in keep)
    for name in gone:
        _remove(out / name)
    return gone


def invalidate_derived(out: Path) -> list[str]:
    """Delete :data:`DERIVED_OUTPUTS` of ``out`` (call before a run's frames change)."""
    gone = [n for n in DERIVED_OUTPUTS if (Path(out) / n).exists()]
    for name in gone:
        _remove(Path(out) / name)
    return gone


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    if os.name != "posix":  # os.kill(pid, 0) would terminate the process on Windows
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def _staging_pid(path: Path, kind: str) -> int | None:
    """The pid in ``.<name>.<kind>-<pid>-XXXX``, or None if the name does not parse."""
    rest = path.name.rsplit(f".{kind}-", 1)[-1]
    head = rest.split("-", 1)[0]
    return int(head) if head.isdigit() else None


def _staging_folders(out: Path, kind: str) -> list[Path]:
    pattern = str(out.parent / f".{glob.escape(out.name)}.{kind}-*")
    return [Path(p) for p in sorted(glob.glob(pattern)) if Path(p).is_dir()]


def clean_stale_staging(out: Path) -> list[Path]:
    """Tidy what a killed ``--overwrite`` of ``out`` left beside it; returns what was handled.

    An unfinished new run (``.<name>.tmp-<pid>-*`` of a process that is gone) is
    deleted. An old run moved aside (``.<name>.old-<pid>-*``) is moved back if the
    kill came between the two renames of the swap (``out`` missing), else deleted.
    Folders of a live process (a concurrent run) are left alone.
    """
    out = Path(out).resolve()
    handled: list[Path] = []
    for kind in ("old", "tmp"):  # restore an old run before deleting an unfinished new one
        for folder in _staging_folders(out, kind):
            pid = _staging_pid(folder, kind)
            if pid is None or _pid_alive(pid):
                continue
            if kind == "old" and not out.exists():
                os.rename(folder, out)
                log.warning("restored the earlier run %s, left aside by an interrupted --overwrite", out)
            else:
                shutil.rmtree(folder, ignore_errors=True)
                log.warning("removed %s, left by an interrupted --overwrite", folder)
            handled.append(folder)
    return handled


def _link_or_copy(src: str, dst: str) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def _carry_over(entry: Path, dst: Path) -> None:
    """Put a user's file or folder ``entry`` of the old run at ``dst`` (hard links where possible)."""
    if entry.is_symlink():
        os.symlink(os.readlink(entry), dst)
    elif entry.is_dir():
        shutil.copytree(entry, dst, symlinks=True, copy_function=_link_or_copy)
    else:
        _link_or_copy(str(entry), str(dst))


def swap_in(staging: Path, out: Path) -> list[str]:
    """Replace the folder ``out`` by ``staging``, carrying over user files; returns their names.

    The user files are linked (or copied) into ``staging`` first, so they survive a
    kill at any point; then ``out`` is renamed aside, ``staging`` renamed to ``out``,
    and the old folder removed.
    """
    staging, out = Path(staging), Path(out).resolve()
    carried: list[str] = []
    if out.is_dir():
        for entry in sorted(out.iterdir()):
            if not is_run_output(entry.name) and not (staging / entry.name).exists():
                _carry_over(entry, staging / entry.name)
                carried.append(entry.name)
    if out.exists() or out.is_symlink():
        aside = out.parent / f".{out.name}.old-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        os.rename(out, aside)
        try:
            os.rename(staging, out)
        except BaseException:
            os.rename(aside, out)
            raise
        _remove(aside)
    else:
        os.rename(staging, out)
    return carried


@dataclass
class StagedRun:
    """The folder a staged run writes into, and (after the swap) the user files carried over."""

    path: Path
    carried: list[str] = field(default_factory=list)


@contextmanager
def staged_replacement(out: Path) -> Iterator[StagedRun]:
    """Yield an empty folder beside ``out`` to write a new run into; swap it in on success.

    On any exception (or Ctrl-C) the folder is deleted and ``out`` is untouched; a
    SIGKILL leaves it behind for :func:`clean_stale_staging`.
    """
    out = Path(out).resolve()
    cwd = Path.cwd().resolve()
    if cwd == out or out in cwd.parents:
        raise InputError(f"--overwrite would replace {out}, which holds the current folder; "
                         "run from outside it, or use another --out")
    out.parent.mkdir(parents=True, exist_ok=True)
    clean_stale_staging(out)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-{os.getpid()}-", dir=out.parent))
    os.chmod(staging, 0o777 & ~_umask())  # mkdtemp makes 0700; a run folder gets the usual mode
    run = StagedRun(staging)
    try:
        yield run
        run.carried = swap_in(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
