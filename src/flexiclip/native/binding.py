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

__all__ = ["ADDRESS", "BACKENDS", "I64", "REAL_NAMES", "bound", "c_function", "check_backend", "native_missing", "ptr"]

#: ``backend`` values of every function with a kernel: ``auto`` (the kernel where it runs,
#: else torch), ``native`` (the kernel or ``RuntimeError``), ``torch``.
BACKENDS = ("auto", "native", "torch")

#: torch dtypes the kernels are built for, and their precision names (``compile.REALS``).
REAL_NAMES = {torch.float32: "float32", torch.float64: "float64"}
_CTYPES = {"float32": ctypes.c_float, "float64": ctypes.c_double}

T = TypeVar("T")

#: The ctypes of the kernels' integer (``int64_t``) and pointer arguments.
I64, ADDRESS = ctypes.c_int64, ctypes.c_void_p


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


def c_function(lib: ctypes.CDLL, name: str, argtypes: list[Any], restype: Any = None) -> Any:
    """``lib.name`` with its ctypes signature set (``restype`` ``None``: it returns nothing)."""
    fn = getattr(lib, name)
    fn.argtypes, fn.restype = argtypes, restype
    return fn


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
