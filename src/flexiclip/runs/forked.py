"""One writer task in a forked child process: the second core for work that holds the GIL.

The writers of a run folder are mostly Python and C that keep the GIL (resvg's pictures of
the frames, Pillow's previews, the Lottie and SVG documents), so threads overlap them little.
:func:`start_forked` runs one task in a child made by ``fork``: it starts with the parent's
memory (the final motion, the clipart, the mesh) without copying or pickling any of it,
writes its files, and sends back only its (pickled) result.

Forking is done only where it is safe: on Linux, from a process with a single Python thread
(the command line; the web app and Ray workers run their own threads, so there the task runs
in a thread as before), and the task must not use torch (the child never touches torch's
thread pools). Errors in the child are raised in the parent by :meth:`Pending.result`.
"""

from __future__ import annotations

import os
import pickle
import sys
import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, Generic, TypeVar

T = TypeVar("T")


def fork_is_safe() -> bool:
    """Whether :func:`start_forked` forks here: Linux, ``os.fork``, one Python thread."""
    return sys.platform.startswith("linux") and hasattr(os, "fork") and threading.active_count() == 1


class Pending(Generic[T]):
    """A task started by :func:`start_forked`; :meth:`result` waits for it."""

    def __init__(self, pid: int = 0, read_fd: int = -1, future: Future[T] | None = None,
                 pool: ThreadPoolExecutor | None = None) -> None:
        self._pid, self._fd, self._future, self._pool = pid, read_fd, future, pool

    def result(self) -> T:
        """The task's return value; its error is raised here (once the child has ended)."""
        if self._future is not None:
            assert self._pool is not None
            try:
                return self._future.result()
            finally:
                self._pool.shutdown()
        with os.fdopen(self._fd, "rb") as pipe:  # read to the end before waiting: a full pipe blocks the child
            payload = pipe.read()
        _, status = os.waitpid(self._pid, 0)
        if not payload:
            code = os.waitstatus_to_exitcode(status)
            why = f"signal {-code}" if code < 0 else f"exit status {code}"
            raise RuntimeError(f"the output writer process ended without a result ({why})")
        kind, value = pickle.loads(payload)
        if kind == "error":
            raise value
        result: T = value
        return result


def _child(task: Callable[[], Any], write_fd: int) -> None:
    """Run ``task`` in the forked child, send ``("ok", result)`` or ``("error", exception)``, and end."""
    code = 0
    try:
        try:
            payload = pickle.dumps(("ok", task()))
        except BaseException as exc:  # every error goes back to the parent, which raises it
            try:
                payload = pickle.dumps(("error", exc))
            except Exception:  # an exception that does not pickle: its type and message
                payload = pickle.dumps(("error", RuntimeError(f"{type(exc).__name__}: {exc}")))
        with os.fdopen(write_fd, "wb") as pipe:
            pipe.write(payload)
    except BaseException:
        code = 1
    finally:
        os._exit(code)  # never return into the parent's code, and run none of its exit handlers


def start_forked(task: Callable[[], T]) -> Pending[T]:
    """Start ``task`` in a forked child process (where :func:`fork_is_safe`), else in a thread.

    ``task`` must not use torch, and its result must pickle. It runs on a copy of this
    process's memory: what it changes there is lost, only its result comes back.
    """
    if not fork_is_safe():
        pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="flexiclip-write")
        return Pending(future=pool.submit(task), pool=pool)
    read_fd, write_fd = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()  # nothing buffered is written twice
    pid = os.fork()
    if pid == 0:
        os.close(read_fd)
        _child(task, write_fd)
    os.close(write_fd)
    return Pending(pid=pid, read_fd=read_fd)
