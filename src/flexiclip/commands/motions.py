"""``flexiclip motions``: list the built-in motions and bundled clips of ``animate --motion``."""

from __future__ import annotations

import argparse

HELP = "list the built-in motions and bundled mocap clips of `animate --motion`"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """``flexiclip motions`` takes no options."""


def run(args: argparse.Namespace) -> int:
    """Print one line per built-in motion and bundled clip: its name and what it does."""
    from flexiclip.mocap.library import library

    motions = library()
    width = max(map(len, motions))
    for name, description in motions.items():
        print(f"{name:<{width}}  {description}")
    return 0
