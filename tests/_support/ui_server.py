"""A ``flexiclip ui`` server in a subprocess on a free 127.0.0.1 port (for the web-app tests)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

from PIL import Image

STARTUP_SECONDS = 180.0


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class UIServer:
    """``flexiclip ui --port P --workdir DIR [extra]``; :meth:`stop` ends it (by its own pid)."""

    def __init__(self, workdir: Path, extra: list[str] | None = None, env: dict[str, str] | None = None) -> None:
        self.workdir = Path(workdir)
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}/"
        self.log = self.workdir.parent / f"server-{self.port}.log"
        env = dict(os.environ, PYTHONUNBUFFERED="1", **(env or {}))
        cmd = [sys.executable, "-c", "import sys; from flexiclip.cli import main; sys.exit(main())",
               "ui", "--port", str(self.port), "--workdir", str(self.workdir), "--threads", "1", *(extra or [])]
        self._log = self.log.open("w")
        self.proc = subprocess.Popen(cmd, stdout=self._log, stderr=subprocess.STDOUT, env=env)
        self._wait()

    def _wait(self) -> None:
        deadline = time.monotonic() + STARTUP_SECONDS
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"flexiclip ui exited with {self.proc.returncode}: {self.log.read_text()[-2000:]}")
            try:
                with urllib.request.urlopen(self.url, timeout=5) as r:
                    if r.status == 200:
                        return
            except urllib.error.HTTPError:  # answering (a login page, say)
                return
            except OSError:
                time.sleep(1.0)
        self.stop()
        raise RuntimeError(f"flexiclip ui did not answer within {STARTUP_SECONDS:.0f} s")

    def alive(self) -> bool:
        return self.proc.poll() is None

    def peak_memory_bytes(self) -> int:
        """The server's peak resident memory so far (``VmHWM``, Linux)."""
        for line in Path(f"/proc/{self.proc.pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
        raise RuntimeError("no VmHWM in /proc (not Linux?)")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()


def gif_frames(path: str) -> int:
    """Frames the GIF shows: Pillow writes a frame equal to the one before as one longer frame."""
    with Image.open(path) as im:
        durations = []
        for k in range(im.n_frames):
            im.seek(k)
            durations.append(int(im.info.get("duration", 0)))
    shortest = min(d for d in durations if d > 0) if any(durations) else 1
    return int(round(sum(durations) / shortest)) if any(durations) else len(durations)
