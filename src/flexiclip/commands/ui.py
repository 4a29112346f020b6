"""``flexiclip ui``: serve the web app (:func:`flexiclip.ui.server.serve`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from flexiclip.commands.options import add_threads_option

HELP = 'serve the web app (needs pip install "flexiclip[ui]")'


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``flexiclip ui``."""
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=7860, help="port (default 7860)")
    p.add_argument("--workdir", type=Path, default=Path("flexiclip_ui"),
                   help="folder for uploads and runs, one subfolder per browser session (default flexiclip_ui)")
    p.add_argument("--model", default=None,
                   help="text-to-video model (hub id or folder) for text-prompt runs (default: animate's default)")
    p.add_argument("--max-upload-mb", type=float, default=20.0, help="largest accepted upload (default 20)")
    add_threads_option(p)


def run(args: argparse.Namespace) -> int:
    """Serve until interrupted."""
    from flexiclip.hardware import apply_threads
    from flexiclip.ui.server import serve

    apply_threads(args.threads)
    serve(args.host, args.port, args.workdir, model=args.model, max_upload_mb=args.max_upload_mb)
    return 0
