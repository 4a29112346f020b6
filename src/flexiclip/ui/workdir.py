"""The server's work folder: one folder per browser session, size-checked uploads.

Everything the web app writes goes below ``workdir``::

    workdir/
      gradio/                 Gradio's own upload and output cache (GRADIO_TEMP_DIR)
      sessions/<id>/          one per browser session (id: a hash of Gradio's session hash)
        inputs/               uploaded cliparts, rigs and keyframes files, copied here
        rig.json              the rig as edited in the page
        keyframes.json        the key poses of the pose editor (written at each run)
        runs/run_001/ ...     run folders of ``flexiclip animate``, plus run_001.zip
"""

from __future__ import annotations

import hashlib
import re
import shutil
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flexiclip.clipart.load import SUPPORTED_EXTENSIONS
from flexiclip.errors import InputError
from flexiclip.io_utils import inside

#: Largest accepted upload (clipart, rig or keyframes file), in bytes.
DEFAULT_MAX_UPLOAD_BYTES = 20 * 1024 * 1024


def safe_file_name(name: str, default: str = "upload") -> str:
    """A file name made of ``[A-Za-z0-9._-]`` only, no leading dot, at most 80 characters."""
    stem = Path(str(name)).name
    cleaned = re.sub(r"[^A-Za-z0-9._-]+", "_", stem).lstrip("._")[:80]
    return cleaned or default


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
    """

    folder: Path
    cancel: threading.Event = field(default_factory=threading.Event)
    view: Any = None
    editor: Any = None
    rig_pick: int | None = None
    _runs: int = 0

    @property
    def inputs(self) -> Path:
        return inside(self.folder, "inputs")

    def import_upload(self, upload: str | Path, max_bytes: int, kinds: tuple[str, ...] = SUPPORTED_EXTENSIONS,
                      what: str = "clipart") -> Path:
        """Copy an uploaded file into ``inputs/`` after checking its type and size.

        Raises
        ------
        InputError
            Missing file, unsupported extension, or larger than ``max_bytes``.
        """
        src = Path(upload)
        if not src.is_file():
            raise InputError(f"upload not found: {src.name}")
        ext = src.suffix.lower()
        if ext not in kinds:
            raise InputError(f"{src.name}: unsupported {what} file type {ext or '(none)'!r}; "
                             f"supported: {', '.join(kinds)}")
        size = src.stat().st_size
        if size > max_bytes:
            raise InputError(f"{src.name} is {size / 1e6:.1f} MB; uploads are limited to {max_bytes / 1e6:.0f} MB")
        self.inputs.mkdir(parents=True, exist_ok=True)
        dest = inside(self.inputs, safe_file_name(src.name))
        if src.resolve() != dest:
            shutil.copyfile(src, dest)
        return dest

    def new_run_folder(self) -> Path:
        """``runs/run_NNN``, the first number not used yet (not created)."""
        runs = inside(self.folder, "runs")
        runs.mkdir(parents=True, exist_ok=True)
        while True:
            self._runs += 1
            path = inside(runs, f"run_{self._runs:03d}")
            if not path.exists() and not path.with_suffix(".zip").exists():
                return path


class Workdir:
    """Hands out :class:`Session` folders below ``root / "sessions"``.

    Parameters
    ----------
    root : Path
        The server's work folder (created).
    max_upload_bytes : int
        Upload size limit.
    """

    def __init__(self, root: Path, max_upload_bytes: int = DEFAULT_MAX_UPLOAD_BYTES) -> None:
        self.root = Path(root).resolve()
        self.root.mkdir(parents=True, exist_ok=True)
        self.max_upload_bytes = int(max_upload_bytes)
        self._sessions: dict[str, Session] = {}
        self._lock = threading.Lock()

    @property
    def gradio_cache(self) -> Path:
        """Folder for Gradio's upload/output cache (set as ``GRADIO_TEMP_DIR``)."""
        return inside(self.root, "gradio")

    def session(self, session_hash: str | None) -> Session:
        """The session for a browser's Gradio session hash (created on first use)."""
        key = str(session_hash or "anonymous")
        with self._lock:
            found = self._sessions.get(key)
            if found is None:
                digest = hashlib.sha256(key.encode("utf-8")).hexdigest()[:16]
                folder = inside(inside(self.root, "sessions"), digest)
                folder.mkdir(parents=True, exist_ok=True)
                found = self._sessions[key] = Session(folder)
            return found
