"""Writing outputs safely: atomically, and only inside the chosen folder."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from flexiclip.errors import InputError


def inside(out_dir: Path, name: str | Path) -> Path:
    """``out_dir / name``, refusing any name that would escape ``out_dir``."""
    base = Path(out_dir).resolve()
    path = (base / name).resolve()
    if path != base and base not in path.parents:
        raise InputError(f"refusing to write {name!s}: it lies outside the output folder {base}")
    return path


def atomic_write(path: Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it over ``path``.

    What ``write`` returns is ignored.

    A crash or error mid-write leaves any earlier ``path`` untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # keep the real suffix last: writers such as np.savez append one otherwise
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.tmp-", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; outputs get the usual mode
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def atomic_write_bytes(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    return atomic_write(path, lambda p: p.write_bytes(data))


def run_concurrently(*tasks: Callable[[], Any]) -> list[Any]:
    """Run ``tasks`` at once, the first in the calling thread and the others in threads.

    For output writers whose time goes to encoders that release the GIL (zlib, image
    quantisation, an ffmpeg subprocess): they overlap with each other and with Python
    work. Every task runs to its end; then the first error (in task order) is raised.

    Returns
    -------
    list
        The tasks' results, in order.
    """
    if len(tasks) <= 1:
        return [task() for task in tasks]
    with ThreadPoolExecutor(max_workers=len(tasks) - 1, thread_name_prefix="flexiclip-write") as pool:
        futures = [pool.submit(task) for task in tasks[1:]]
        try:
            first: Any = tasks[0]()
            error: BaseException | None = None
        except BaseException as exc:  # re-raised below, once the other writers have finished
            first, error = None, exc
        results = [first]
        for future in futures:
            try:
                results.append(future.result())
            except BaseException as exc:
                results.append(None)
                error = error or exc
    if error is not None:
        raise error
    return results
