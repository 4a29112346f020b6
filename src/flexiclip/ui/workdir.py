"""The server's work folder: one folder per browser session, size-checked uploads.

Everything the web app writes goes below ``workdir``::

    workdir/
      gradio/                 Gradio's own upload cache (GRADIO_TEMP_DIR); never served back
        out/<token>/NAME      what a session was shown or offered (its only files served,
                              as attachments, under unguessable tokens)
      sessions/<id>/          one per browser session (id: a hash of Gradio's session hash);
                              never served
        inputs/load_NNN/      the current load's uploads (clipart and rig files), copied here
        inputs/keys/          uploaded keyframes files
        rig.json              the rig as edited in the page
        runs/run_001/ ...     run folders of ``flexiclip animate``, plus run_001.zip

A closed tab's session frees its memory (clipart, solvers, key poses) at once; a session
idle for longer than ``idle_seconds`` is forgotten with its files, published copies
included. Gradio's cached uploads age out after as long (``delete_cache``).
"""

from __future__ import annotations

import hashlib
import re
import secrets
import shutil
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flexiclip.clipart.load import SUPPORTED_EXTENSIONS
from flexiclip.errors import InputError
from flexiclip.io_utils import inside
from flexiclip.ui.limits import MB

#: Largest accepted upload (clipart, rig or keyframes file), in bytes.
DEFAULT_MAX_UPLOAD_BYTES = 20 * MB


#: A session untouched for this long is forgotten (memory and files).
DEFAULT_IDLE_SECONDS = 3600.0
#: Size cap of the work folder.
DEFAULT_MAX_WORKDIR_BYTES = 2000 * MB


def safe_file_name(name: str, default: str = "upload", limit: int = 80) -> str:
    """A file name made of ``[A-Za-z0-9._-]`` only, no leading dot, at most ``limit`` characters;
    a long name is cut in its stem, so it keeps its extension."""
    cleaned = re.sub(r"[^A-Za-z0-9._-]+", "_", Path(str(name)).name).lstrip("._")
    suffix = Path(cleaned).suffix if len(Path(cleaned).suffix) <= 16 else ""
    stem = cleaned[: len(cleaned) - len(suffix)]
    cleaned = (stem[: max(1, limit - len(suffix))] + suffix) if stem else ""
    return cleaned or default


def discard(path: str | Path | None, within: Path) -> None:
    """Delete a refused upload (Gradio's cached copy, or the session's) if it lies below
    ``within`` (the work folder: a file elsewhere, such as a bundled example, is never
    touched); missing is fine."""
    if path:
        target = Path(path).resolve()
        if Path(within).resolve() in target.parents:
            target.unlink(missing_ok=True)


@dataclass
class Session:
    """One browser session's folder and run state.

    Attributes
    ----------
    folder : Path
        ``workdir/sessions/<id>``.
    cancel : threading.Event
        Set by the page's Cancel button; the running animation stops after its step.
    view : ClipartView or None
        The loaded clipart with its edited rig (kept here, not in a ``gr.State``: it holds
        factorised solvers).
    editor : PoseEditor or None
        Key poses of the pose editor.
    rig_pick : int or None
        Keypoint picked in the rig view by a first "move" click.
    rig_origin : str
        Which rig the clipart has and where it came from, as the page says it.
    motion : MotionUpload or None
        The uploaded motion file (:mod:`flexiclip.ui.motion_files`), if any.
    shown_run : RunFiles or None
        The finished run whose results the page shows (None while a run is queued or running).
    last_used : float
        ``time.monotonic()`` of the session's last action.
    running : bool
        A run of this session is queued or in progress (the session is not expired then).
    uploads : set[Path]
        Gradio's cached copies of this session's uploads (shared by identical uploads of
        other sessions, so they are left to Gradio's ``delete_cache``).
    published : dict[str, list[Path]]
        What each page slot (``rig``, ``pose``, ``run``, ``keys``) shows, as published copies.
    """

    folder: Path
    cancel: threading.Event = field(default_factory=threading.Event)
    view: Any = None
    editor: Any = None
    rig_pick: int | None = None
    rig_origin: str = ""
    motion: Any = None
    shown_run: Any = None
    last_used: float = field(default_factory=time.monotonic)
    running: bool = False
    uploads: set[Path] = field(default_factory=set)
    published: dict[str, list[Path]] = field(default_factory=dict)

    @property
    def inputs(self) -> Path:
        return inside(self.folder, "inputs")

    def import_upload(self, upload: str | Path, max_bytes: int, kinds: tuple[str, ...] = SUPPORTED_EXTENSIONS,
                      what: str = "clipart", into: Path | None = None) -> Path:
        """Copy an uploaded file into ``into`` (default ``inputs/``) after checking its type and
        size; a refused upload is deleted.

        Raises
        ------
        InputError
            Missing file, unsupported extension, or larger than ``max_bytes``.
        """
        src = Path(upload)
        if not src.is_file():
            raise InputError(f"upload not found: {src.name}")
        self.uploads.add(src)
        try:
            ext = src.suffix.lower()
            if ext not in kinds:
                raise InputError(f"{src.name}: unsupported {what} file type {ext or '(none)'!r}; "
                                 f"supported: {', '.join(kinds)}")
            size = src.stat().st_size
            if size > max_bytes:
                raise InputError(f"{src.name} is {size / MB:.1f} MB; uploads are limited to {max_bytes / MB:g} MB")
        except InputError:
            discard(src, self.folder.parent.parent)
            raise
        folder = inside(self.folder, into or self.inputs)
        folder.mkdir(parents=True, exist_ok=True)
        dest = inside(folder, safe_file_name(src.name))
        if src.resolve() != dest:
            shutil.copyfile(src, dest)
        return dest

    def new_load_folder(self) -> Path:
        """A fresh, empty ``inputs/load_NNN`` for one load's uploads."""
        self.inputs.mkdir(parents=True, exist_ok=True)
        n = 1
        while (self.inputs / f"load_{n:03d}").exists():
            n += 1
        folder = inside(self.inputs, f"load_{n:03d}")
        folder.mkdir()
        return folder

    def keep_load_folder(self, folder: Path) -> None:
        """After a load: drop the folders of earlier loads (their clipart is no longer shown)."""
        for old in self.inputs.glob("load_*"):
            if old.is_dir() and old != folder:
                shutil.rmtree(old, ignore_errors=True)

    def new_run_folder(self) -> Path:
        """``runs/run_NNN``, the lowest number not used yet (not created): a refused or
        failed run whose folder was removed gives its number back."""
        runs = inside(self.folder, "runs")
        runs.mkdir(parents=True, exist_ok=True)
        n = 1
        while True:
            path = inside(runs, f"run_{n:03d}")
            if not path.exists() and not path.with_suffix(".zip").exists():
                return path
            n += 1

    def remove_run(self, out: Path) -> None:
        """Delete a run folder and its zip (a run that did not finish)."""
        shutil.rmtree(out, ignore_errors=True)
        Path(out).with_suffix(".zip").unlink(missing_ok=True)


class Workdir:
    """Hands out :class:`Session` folders below ``root / "sessions"`` and publishes their results.

    Parameters
    ----------
    root : Path
        The server's work folder (created).
    max_upload_bytes : int
        Upload size limit.
    idle_seconds : float
        A session idle this long is forgotten (memory and files).
    max_bytes : int
        Size cap of the work folder (sessions and published copies): before a load or a run,
        the least recently used other sessions are forgotten until it fits.
    """

    def __init__(self, root: Path, max_upload_bytes: int = DEFAULT_MAX_UPLOAD_BYTES,
                 idle_seconds: float = DEFAULT_IDLE_SECONDS, max_bytes: int = DEFAULT_MAX_WORKDIR_BYTES) -> None:
        self.root = Path(root).resolve()
        self.root.mkdir(parents=True, exist_ok=True)
        self.max_upload_bytes = int(max_upload_bytes)
        self.idle_seconds = float(idle_seconds)
        self.max_bytes = int(max_bytes)
        self._sessions: dict[str, Session] = {}
        self._published: set[Path] = set()
        self._lock = threading.RLock()

    @property
    def gradio_cache(self) -> Path:
        """Folder for Gradio's upload cache (set as ``GRADIO_TEMP_DIR``)."""
        return inside(self.root, "gradio")

    @property
    def sessions_root(self) -> Path:
        return inside(self.root, "sessions")

    def session(self, session_hash: str | None) -> Session:
        """The session for a browser's Gradio session hash (created on first use); idle
        sessions of others are forgotten first."""
        key = str(session_hash or "anonymous")
        with self._lock:
            self.expire(keep=key)
            found = self._sessions.get(key)
            if found is None:
                digest = hashlib.sha256(key.encode("utf-8")).hexdigest()[:16]
                folder = inside(self.sessions_root, digest)
                folder.mkdir(parents=True, exist_ok=True)
                found = self._sessions[key] = Session(folder)
            found.last_used = time.monotonic()
            return found

    def __len__(self) -> int:
        return len(self._sessions)

    def expire(self, keep: str | None = None, now: float | None = None) -> list[str]:
        """Forget the sessions idle for longer than ``idle_seconds`` (not ``keep``, not running)."""
        now = time.monotonic() if now is None else now
        with self._lock:
            old = [k for k, s in self._sessions.items()
                   if k != keep and not s.running and now - s.last_used > self.idle_seconds]
            for key in old:
                self.forget(key)
            return old

    def forget(self, session_hash: str | None) -> None:
        """Drop a session: its state, its folder, its uploads and what it published."""
        with self._lock:
            sess = self._sessions.pop(str(session_hash or "anonymous"), None)
            if sess is None:
                return
            for slot in list(sess.published):
                self.unpublish(sess, slot)
        sess.view = sess.editor = None  # Gradio's cached uploads age out by its delete_cache
        shutil.rmtree(sess.folder, ignore_errors=True)

    def used_bytes(self) -> int:
        """Bytes of files in the work folder (sessions, Gradio's cache, published copies)."""
        return sum(p.stat().st_size for p in self.root.rglob("*") if p.is_file())

    def make_room(self, sess: Session, need: int = 0) -> None:
        """Forget the least recently used other sessions (not running) until the work folder
        has ``need`` bytes free under :attr:`max_bytes`.

        Raises
        ------
        InputError
            Still full (the other sessions are running): the request is refused.
        """
        with self._lock:
            used = self.used_bytes()
            others = sorted((s.last_used, k) for k, s in self._sessions.items() if s is not sess and not s.running)
            while used + need > self.max_bytes and others:
                self.forget(others.pop(0)[1])
                used = self.used_bytes()
            if used + need > self.max_bytes:
                raise InputError(f"the server's work folder is full ({used / MB:.0f} MB of {self.max_bytes / MB:.0f}"
                                 " MB); try again later")

    def release(self, session_hash: str | None) -> None:
        """Free a session's memory (its tab was closed); its files go when it expires."""
        with self._lock:
            sess = self._sessions.get(str(session_hash or "anonymous"))
            if sess is not None and not sess.running:
                sess.view = sess.editor = None
                sess.rig_pick = None

    def discard(self, *paths: str | Path | None) -> None:
        """:func:`discard` each of ``paths`` that lies in the work folder."""
        for path in paths:
            discard(path, self.root)

    def publish(self, sess: Session, slot: str, paths: list[Path]) -> list[Path]:
        """Copies of ``paths`` under ``gradio/out/<random token>/``, the only files the server
        serves (as attachments); they replace what ``slot`` showed before."""
        out: list[Path] = []
        with self._lock:
            self.unpublish(sess, slot)
            for path in paths:
                folder = inside(inside(self.gradio_cache, "out"), secrets.token_urlsafe(24))
                folder.mkdir(parents=True)
                dest = inside(folder, safe_file_name(Path(path).name))
                shutil.copyfile(path, dest)
                out.append(dest)
            self._published.update(out)
            sess.published[slot] = out
        return out

    def unpublish(self, sess: Session, slot: str) -> None:
        with self._lock:
            for path in sess.published.pop(slot, []):
                self._published.discard(path)
                shutil.rmtree(path.parent, ignore_errors=True)

    def is_published(self, path: str | Path) -> bool:
        """Whether ``path`` is a published result (what the file guard lets through)."""
        try:
            resolved = Path(path).resolve()
        except (OSError, ValueError):
            return False
        with self._lock:
            return resolved in self._published

    def scrub(self, text: str) -> str:
        """``text`` without this server's folders (session paths become relative)."""
        for folder in sorted((str(s.folder) for s in self._sessions.values()), key=len, reverse=True):
            text = text.replace(folder + "/", "").replace(folder, ".")
        return text.replace(str(self.root) + "/", "").replace(str(self.root), "the work folder")
