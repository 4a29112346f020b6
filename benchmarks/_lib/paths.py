"""Where the benchmarks find the repository, the bundled examples and the shared cliparts."""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "src" / "flexiclip" / "examples"
#: The AniClipart samples beside the checkout (``NAME/NAME_scaled.svg``), when present.
SHARED_CLIPARTS = REPO.parent / "shared" / "cliparts"
