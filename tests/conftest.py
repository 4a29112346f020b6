"""Shared fixtures."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_CLIPARTS = REPO.parent / "shared" / "cliparts"
CLIPART_NAMES = ["bat2", "dolphin2", "man_dance", "man_jump", "man_rap", "woman_wave"]


@pytest.fixture(scope="session")
def shared_cliparts() -> Path:
    """Folder of AniClipart sample cliparts beside the checkout (skips if absent)."""
    if not SHARED_CLIPARTS.is_dir():
        pytest.skip(f"shared cliparts not found at {SHARED_CLIPARTS}")
    return SHARED_CLIPARTS
