"""Shared fixtures; the test cliparts and other helpers live in :mod:`tests._support`."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from tests._support.cliparts import SHARED_CLIPARTS
from tests._support.runs import pip_run_config


@pytest.fixture(scope="session")
def shared_cliparts() -> Path:
    """Folder of AniClipart sample cliparts beside the checkout (skips if absent).

    For tests of data found only there; prefer :data:`CLIPARTS`, which always holds
    the bundled cliparts.
    """
    if not SHARED_CLIPARTS.is_dir():
        pytest.skip(f"shared cliparts not found at {SHARED_CLIPARTS}")
    return SHARED_CLIPARTS


@pytest.fixture(scope="session", autouse=True)
def one_torch_thread():
    """Tests use tiny tensors: one torch thread is as fast, and immune to the 10-20x
    stalls two threads show on a 2-core machine whose other core is busy."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def pip_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished run folder of Pip (:func:`tests._support.runs.pip_run_config`), made once.

    Shared by every test that needs a finished run: read it, or copy it to change it.
    """
    from flexiclip.train.animate import animate

    out = tmp_path_factory.mktemp("pip_run") / "run"
    animate(pip_run_config(out), progress=False)
    return out

