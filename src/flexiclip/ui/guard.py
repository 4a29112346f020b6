"""The web app's outer wall: an ASGI middleware in front of Gradio.

- ``GET/HEAD …/file=PATH`` answers only for files the app published for a session
  (:meth:`~flexiclip.ui.workdir.Workdir.is_published`: copies under unguessable names),
  always as an attachment with ``nosniff`` and a sandboxing CSP; anything else (uploads,
  session folders, URLs Gradio would fetch) is 404. So an uploaded HTML or SVG is never
  served back, inline or not, and a path learned elsewhere opens nothing.
- ``…/proxy=`` (Gradio's fetch-on-behalf route) is 404: the app makes no outbound fetch.
- An upload request (``POST …/upload``) must state its length and stay within the
  per-request limit (all files together); any request body over it gets 413.
- Every response says ``X-Content-Type-Options: nosniff``.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

#: Headers of every served result (replacing Gradio's own disposition and caching).
RESULT_HEADERS = {
    b"content-security-policy": b"default-src 'none'; sandbox",
    b"cache-control": b"private, max-age=3600",
}


async def _plain(send: Send, status: int, text: str) -> None:
    body = text.encode("utf-8")
    headers = [(b"content-type", b"text/plain; charset=utf-8"), (b"content-length", str(len(body)).encode()),
               (b"x-content-type-options", b"nosniff")]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})


def _header(scope: Scope, name: bytes) -> bytes | None:
    for key, value in scope.get("headers", []):
        if key.lower() == name:
            return bytes(value)
    return None


class FileGuard:
    """ASGI middleware: see the module docstring.

    Parameters
    ----------
    app : ASGI app
        Gradio's FastAPI app.
    is_published : callable
        ``is_published(path) -> bool``: whether a ``file=`` path may be served.
    max_request_bytes : int
        Largest request body (an upload request's files together).
    """

    def __init__(self, app: ASGIApp, is_published: Callable[[str], bool], max_request_bytes: int) -> None:
        self.app = app
        self.is_published = is_published
        self.max_request_bytes = int(max_request_bytes)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope.get("type") != "http":
            await self.app(scope, receive, send)
            return
        path: str = scope.get("path", "")
        method: str = scope.get("method", "GET")
        length = _header(scope, b"content-length")
        if length is not None and (not length.strip().isdigit() or int(length) > self.max_request_bytes):
            await _plain(send, 413, f"request larger than this server's {self.max_request_bytes} bytes")
            return
        if method == "POST" and path.rstrip("/").endswith("/upload") and length is None:
            await _plain(send, 411, "uploads must state their Content-Length")
            return
        if "/proxy=" in path:
            await _plain(send, 404, "not found")
            return
        served = "/file=" in path
        if served and not self.is_published(path.split("/file=", 1)[1]):
            await _plain(send, 404, "not found")
            return

        async def send_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                replaced = (*RESULT_HEADERS, b"content-disposition") if served else ()
                headers = [(k, v) for k, v in message.get("headers", [])
                           if k.lower() not in replaced and k.lower() != b"x-content-type-options"]
                headers.append((b"x-content-type-options", b"nosniff"))
                if served:
                    name = path.rsplit("/", 1)[-1].encode("ascii", "replace").replace(b'"', b"_")
                    headers += [(b"content-disposition", b'attachment; filename="' + name + b'"'),
                                *RESULT_HEADERS.items()]
                message["headers"] = headers
            await send(message)

        await self.app(scope, receive, send_headers)
