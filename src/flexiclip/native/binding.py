"""What every kernel binding shares: the backend choice, the precisions, pointers, bound libraries.

A binding module (``shade.py``, ``rasterize.py``, …) gives a ``bind(lib, real)`` that sets
its functions' ctypes signatures and returns an object of them; :func:`bound` loads the
kernel (:func:`~flexiclip.native.compile.load_kernel`) and binds it once per precision.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from functools import cache
from typing import Any, TypeVar

import torch
from torch import Tensor

from flexiclip.native.compile import load_kernel

__all__ = ["BACKENDS", "REAL_NAMES", "bound", "check_backend", "native_missing", "ptr"]

#: ``backend`` values of every function with a kernel: ``auto`` (the kernel where it runs,
#: else torch), ``native`` (the kernel or ``RuntimeError``), ``torch``.
BACKENDS = ("auto", "native", "torch")

#: torch dtypes the kernels are built for, and their precision names (``compile.REALS``).
REAL_NAMES = {torch.float32: "float32", torch.float64: "float64"}
_CTYPES = {"float32": ctypes.c_float, "float64": ctypes.c_double}

T = TypeVar("T")


def check_backend(backend: str) -> None:
    """``ValueError`` unless ``backend`` is one of :data:`BACKENDS`."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be auto, native or torch, got {backend!r}")


def native_missing(backend: str, what: str, detail: str) -> None:
    """With ``backend="native"``, the one-line ``RuntimeError`` that the kernel cannot run."""
    if backend == "native":
        raise RuntimeError(f"the C {what} cannot run here ({detail}, or no C compiler)")


def ptr(t: Tensor) -> ctypes.c_void_p:
    """The address of ``t``'s data, for a ctypes call (``t`` must stay alive through it)."""
    return ctypes.c_void_p(t.data_ptr())


def bound(name: str, dtype: torch.dtype, device: torch.device, bind: Callable[[ctypes.CDLL, Any], T],
          extra_flags: tuple[str, ...] = ()) -> T | None:
    """Kernel ``name`` built for ``dtype`` and bound by ``bind(lib, ctypes_real)``, or ``None``.

    ``None`` where the kernel cannot run: not on the CPU, not float32 / float64, or no library
    (no C compiler, a failed build).
    """
    if device.type != "cpu" or dtype not in REAL_NAMES:
        return None
    return _bound(name, REAL_NAMES[dtype], extra_flags, bind)


@cache
def _bound(name: str, real: str, extra_flags: tuple[str, ...], bind: Callable[[ctypes.CDLL, Any], T]) -> T | None:
    lib = load_kernel(name, real, extra_flags)
    return None if lib is None else bind(lib, _CTYPES[real])
