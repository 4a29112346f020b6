"""``serve()``: start the web app (``flexiclip ui``); the Gradio import happens here, on first use.

The server runs offline (``HF_HUB_OFFLINE=1``, set before anything imports the hub
client), serves only what it published for a session (:mod:`flexiclip.ui.guard`), keeps
Gradio's upload cache in ``workdir/gradio`` (never an allowed path) and never serves
``workdir/sessions``.
"""

from __future__ import annotations

import ipaddress
import logging
import os
import sys
from pathlib import Path

from flexiclip.errors import InputError
from flexiclip.ui.limits import MB, WebLimits

log = logging.getLogger(__name__)

INSTALL_HINT = 'the web app needs Gradio: pip install "flexiclip[ui]"'
#: Multipart framing allowed on top of the upload limit in one upload request.
REQUEST_OVERHEAD_BYTES = 64 * 1024


def is_loopback(host: str) -> bool:
    """Whether ``host`` binds this machine only (``127.0.0.0/8``, ``::1``, ``localhost``)."""
    if host.strip().lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip().strip("[]")).is_loopback
    except ValueError:
        return False


def exposure_warning(host: str, auth: tuple[str, str] | None) -> str | None:
    """The warning for binding ``host`` (None on loopback)."""
    if is_loopback(host):
        return None
    who = ("anyone who knows the password you gave --auth" if auth else
           "anyone who can reach it, with no password (add --auth USER:PASS)")
    return (f"serving on {host}, not only on this machine: {who} can use this server, and its traffic is plain "
            "HTTP; put it behind a reverse proxy with TLS (see README, web app)")


def parse_auth(text: str | None) -> tuple[str, str] | None:
    """``USER:PASS`` → ``(user, password)``; None stays None."""
    if text is None:
        return None
    user, sep, password = text.partition(":")
    if not sep or not user or not password:
        raise InputError("--auth takes USER:PASS (both non-empty)")
    return user, password


def serve(host: str = "127.0.0.1", port: int = 7860, workdir: Path = Path("flexiclip_ui"), model: str | None = None,
          max_upload_mb: float = 20.0, block: bool = True, models_dir: Path | None = None,
          auth: str | None = None, idle_minutes: float = 60.0, limits: WebLimits | None = None,
          max_workdir_mb: float = 2000.0):
    """Start the web app on ``host:port``; everything it writes goes below ``workdir``.

    ``model`` is the text-to-video model of text-prompt runs (None: ``animate``'s default,
    if it is in the local hub cache); ``models_dir`` the only folder the page may pick
    models from; ``auth`` ``USER:PASS`` for Gradio's login; a session idle
    ``idle_minutes`` is forgotten. Returns the launched ``gr.Blocks`` (when ``block`` is False).

    Raises
    ------
    InputError
        Gradio is not installed, the port is taken, or an option is malformed.
    """
    from flexiclip.ui.workdir import Workdir

    login = parse_auth(auth)
    if not max_upload_mb > 0:
        raise InputError(f"--max-upload-mb must be > 0, got {max_upload_mb}")
    if models_dir is not None and not Path(models_dir).is_dir():
        raise InputError(f"--models-dir {models_dir} is not a folder")
    if not max_workdir_mb > 0:
        raise InputError(f"--max-workdir-mb must be > 0, got {max_workdir_mb}")
    wd = Workdir(Path(workdir), max_upload_bytes=int(max_upload_mb * MB), idle_seconds=float(idle_minutes) * 60,
                 max_bytes=int(max_workdir_mb * MB))
    web = limits or WebLimits(max_request_bytes=wd.max_upload_bytes + REQUEST_OVERHEAD_BYTES)
    # read at import time by Gradio and the hub client: set them first
    os.environ["GRADIO_TEMP_DIR"] = str(wd.gradio_cache)
    os.environ["HF_HUB_OFFLINE"] = "1"  # the web app never downloads weights
    os.environ["HF_HUB_DISABLE_TELEMETRY"] = "1"
    os.environ["GRADIO_ANALYTICS_ENABLED"] = "False"
    os.environ.setdefault("MPLCONFIGDIR", str(wd.root / "matplotlib"))
    hub = sys.modules.get("huggingface_hub.constants")
    if hub is not None:  # imported already: its offline switch was read then
        setattr(hub, "HF_HUB_OFFLINE", True)  # noqa: B010 - a module attribute the stubs do not list
    try:
        import gradio  # noqa: F401
    except ImportError:
        raise InputError(INSTALL_HINT) from None
    from starlette.middleware import Middleware

    from flexiclip.ui.app import CSS, build_app
    from flexiclip.ui.guard import FileGuard
    from flexiclip.ui.handlers import Actions
    from flexiclip.ui.models import ModelPolicy
    from flexiclip.ui.runs import Runner

    offline = model is None  # no --model: a prompt picks a library motion when the default is not here
    if model is None:
        from flexiclip.train.config import DEFAULT_MODEL

        model = DEFAULT_MODEL
    policy = ModelPolicy(default=model, models_dir=models_dir, offline_prompts=offline).check_default()
    warning = exposure_warning(host, login)
    if warning:
        log.warning(warning)
    demo = build_app(wd, Actions(wd, Runner(), model=policy, limits=web))
    demo.queue(default_concurrency_limit=8)
    guard = Middleware(FileGuard, is_published=wd.is_published, max_request_bytes=web.max_request_bytes)
    try:
        demo.launch(server_name=host, server_port=int(port), max_file_size=wd.max_upload_bytes,
                    blocked_paths=[str(wd.sessions_root)], show_error=True, prevent_thread_lock=not block,
                    quiet=False, footer_links=["api"], ssr_mode=False, css=CSS, auth=login,
                    app_kwargs={"middleware": [guard]})
    except OSError as exc:
        raise InputError(f"cannot serve on {host}:{port}: {exc}") from None
    return demo
