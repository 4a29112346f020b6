"""Build a C kernel into a shared library once, and load it with ctypes.

The library's name holds a hash of everything its machine code depends on: the
source text and the headers beside it, the precision it is built for, the compiler and its flags, and the
CPU (``-march=native``). A second process, or a second run, loads the cached file.
The build writes to a temporary name and renames it into place, so processes that
build at once never load a half-written file.

Where no compiler is found, or the build fails, :func:`load_kernel` returns ``None``
and :func:`unavailable_reason` says why in one line; callers then use their torch
code, which computes the same values.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
from functools import cache, lru_cache
from pathlib import Path

__all__ = ["REALS", "cache_dir", "load_kernel", "unavailable_reason"]

#: Precisions a kernel is built for: the C type each name stands for.
REALS = {"float32": "float", "float64": "double"}

#: Flags of every build. No ``-ffast-math``: NaN and inf must propagate as in torch
#: (the trainer's NaN guard relies on them); ``-ffp-contract=fast`` lets products and sums
#: fuse (FMA), as ISO C mode would not.
FLAGS = ("-O3", "-march=native", "-ffp-contract=fast", "-fno-math-errno", "-fPIC", "-shared", "-std=c99")

_SOURCES = Path(__file__).resolve().parent
_failures: dict[tuple[str, str], str] = {}


def cache_dir() -> Path:
    """Folder of the built libraries: ``$FLEXICLIP_CACHE/native``, else the user cache folder."""
    root = os.environ.get("FLEXICLIP_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "flexiclip")
    return Path(root) / "native"


def _compiler() -> str | None:
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    return None


@lru_cache(maxsize=1)
def _cpu_fingerprint() -> str:
    """What ``-march=native`` depends on: the CPU's model and flags (Linux), else the platform."""
    try:
        text = Path("/proc/cpuinfo").read_text(errors="replace")
        keep = [line for line in text.splitlines() if line.startswith(("model name", "flags", "Features"))]
        return "\n".join(sorted(set(keep)))
    except OSError:
        return f"{platform.machine()} {platform.processor()}"


@lru_cache(maxsize=4)
def _compiler_version(cc: str) -> str:
    try:
        return subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return ""


def _build(cc: str, source: Path, real: str, flags: tuple[str, ...], target: Path) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=target.parent)
    os.close(fd)
    try:
        cmd = [cc, *flags, f"-Dreal={REALS[real]}", f"-DREAL_IS_DOUBLE={int(real == 'float64')}",
               str(source), "-o", tmp, "-lm"]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        if done.returncode != 0:
            first = (done.stderr.strip().splitlines() or ["no message"])[0]
            raise RuntimeError(f"{cc} failed on {source.name}: {first}")
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


@cache
def load_kernel(name: str, real: str, extra_flags: tuple[str, ...] = ()) -> ctypes.CDLL | None:
    """The kernel ``name`` (``native/NAME.c``) built for ``real`` (``"float32"`` or ``"float64"``).

    Parameters
    ----------
    name : str
        The C file's stem, beside this module.
    real : str
        A key of :data:`REALS`; the source sees it as the macro ``real``.
    extra_flags : tuple of str
        Compiler flags after :data:`FLAGS` (a later flag wins, e.g. ``-ffp-contract=off``).

    Returns
    -------
    ctypes.CDLL or None
        ``None`` where no C compiler is found or the build failed
        (:func:`unavailable_reason` says why).
    """
    source = _SOURCES / f"{name}.c"
    cc = _compiler()
    if cc is None:
        _failures[name, real] = "no C compiler (cc, gcc or clang) on PATH"
        return None
    text = source.read_bytes() + b"".join(h.read_bytes() for h in sorted(_SOURCES.glob("*.h")))  # + headers
    flags = FLAGS + tuple(extra_flags)
    key = hashlib.sha256(b"\0".join([text, real.encode(), cc.encode(), " ".join(flags).encode(),
                                     _compiler_version(cc).encode(), _cpu_fingerprint().encode()])).hexdigest()
    last = ""
    for attempt in range(2):
        # the cache folder, else (read-only home) a private folder of this process only: never a
        # shared temporary path another user could have put a library in
        folder = cache_dir() if attempt == 0 else Path(tempfile.mkdtemp(prefix="flexiclip-native-"))
        target = folder / f"{name}-{real}-{key[:16]}.so"
        try:
            if not target.exists():
                _build(cc, source, real, flags, target)
            return ctypes.CDLL(str(target))
        except (OSError, RuntimeError, subprocess.SubprocessError) as exc:
            last = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        finally:
            if attempt == 1:  # loaded (the mapping outlives the file) or failed: nothing to keep
                shutil.rmtree(folder, ignore_errors=True)
    _failures[name, real] = last
    return None


def unavailable_reason(name: str, real: str) -> str | None:
    """Why :func:`load_kernel` returned ``None`` for ``name`` and ``real`` (``None`` if it did not)."""
    return _failures.get((name, real))
