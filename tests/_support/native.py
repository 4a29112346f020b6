"""Tests of the C kernels (:mod:`flexiclip.native`): skipped, with the reason, where one cannot be built.

Under ``CI=true`` such a skip fails the run, so CI always tests the kernels.
"""

from __future__ import annotations

import pytest

from flexiclip.native.compile import load_kernel, unavailable_reason


def require_kernel(name: str, real: str = "float64", extra_flags: tuple[str, ...] = ()) -> None:
    """Skip the calling test unless kernel ``name`` builds and loads here."""
    if load_kernel(name, real, extra_flags) is None:
        pytest.skip(f"the C kernel {name} cannot be built: {unavailable_reason(name, real)}")
