"""``flexiclip ui``: serve the web app (:func:`flexiclip.ui.server.serve`)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from flexiclip.commands.options import add_threads_option

HELP = 'serve the web app (needs pip install "flexiclip[ui]")'
#: What ``run`` imports, loaded first by the console script (:func:`flexiclip.cli.preload_modules`).
PRELOAD = ("flexiclip.api", "flexiclip.ui.app", "flexiclip.ui.handlers")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``flexiclip ui``."""
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1: this machine only; any other prints a warning)")
    p.add_argument("--port", type=int, default=7860, help="port (default 7860)")
    p.add_argument("--workdir", type=Path, default=Path("flexiclip_ui"),
                   help="folder for uploads and runs, one subfolder per browser session (default flexiclip_ui)")
    p.add_argument("--model", default=None,
                   help="text-to-video model for text-prompt runs: a folder, tiny-random, or a hub id already in "
                        "the local cache (never downloaded; default: animate's default if cached)")
    p.add_argument("--models-dir", type=Path, default=None,
                   help="folder of model folders the page's model box may name (default: none; the box takes only "
                        "the server's model)")
    p.add_argument("--max-upload-mb", type=float, default=20.0,
                   help="largest upload request, all its files together, in MB of 10^6 bytes (default 20)")
    p.add_argument("--auth", default=os.environ.get("FLEXICLIP_UI_AUTH"), metavar="USER:PASS",
                   help="ask for this login (Gradio auth; default: $FLEXICLIP_UI_AUTH, else none)")
    p.add_argument("--idle-minutes", type=float, default=60.0,
                   help="forget a session (its memory, uploads and runs) after this long unused (default 60)")
    p.add_argument("--max-workdir-mb", type=float, default=2000.0,
                   help="size cap of --workdir in MB: the least recently used sessions go first (default 2000)")
    add_threads_option(p)


def run(args: argparse.Namespace) -> int:
    """Serve until interrupted."""
    from flexiclip.hardware import apply_threads
    from flexiclip.ui.server import serve

    apply_threads(args.threads)
    serve(args.host, args.port, args.workdir, model=args.model, max_upload_mb=args.max_upload_mb,
          models_dir=args.models_dir, auth=args.auth, idle_minutes=args.idle_minutes,
          max_workdir_mb=args.max_workdir_mb)
    return 0
