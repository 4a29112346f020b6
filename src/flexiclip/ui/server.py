"""``serve()``: start the web app (``flexiclip ui``); the Gradio import happens here, on first use."""

from __future__ import annotations

import logging
import os
from pathlib import Path

from flexiclip.errors import InputError

log = logging.getLogger(__name__)

INSTALL_HINT = 'the web app needs Gradio: pip install "flexiclip[ui]"'


def serve(host: str = "127.0.0.1", port: int = 7860, workdir: Path = Path("flexiclip_ui"), model: str | None = None,
          max_upload_mb: float = 20.0, block: bool = True):
    """Start the web app on ``host:port``; everything it writes goes below ``workdir``.

    ``model`` is the text-to-video model of text-prompt runs (None: ``animate``'s default).
    Returns the launched ``gr.Blocks`` (when ``block`` is False).

    Raises
    ------
    InputError
        Gradio is not installed, or the port is taken.
    """
    from flexiclip.ui.workdir import Workdir

    wd = Workdir(Path(workdir), max_upload_bytes=int(max_upload_mb * 1024 * 1024))
    # Gradio reads its cache folder at import time: keep its uploads and outputs in the workdir
    os.environ["GRADIO_TEMP_DIR"] = str(wd.gradio_cache)
    os.environ.setdefault("GRADIO_ANALYTICS_ENABLED", "False")
    os.environ.setdefault("MPLCONFIGDIR", str(wd.root / "matplotlib"))
    try:
        import gradio  # noqa: F401
    except ImportError:
        raise InputError(INSTALL_HINT) from None
    from flexiclip.ui.app import CSS, build_app
    from flexiclip.ui.handlers import Actions
    from flexiclip.ui.runs import Runner

    if model is None:
        from flexiclip.train.config import DEFAULT_MODEL

        model = DEFAULT_MODEL
    demo = build_app(wd, Actions(wd, Runner(), model=model))
    demo.queue(default_concurrency_limit=8)
    try:
        demo.launch(server_name=host, server_port=int(port), max_file_size=wd.max_upload_bytes,
                    allowed_paths=[str(wd.root)], show_error=True, prevent_thread_lock=not block, quiet=False,
                    footer_links=["api"], ssr_mode=False, css=CSS)
    except OSError as exc:
        raise InputError(f"cannot serve on {host}:{port}: {exc}") from None
    return demo
