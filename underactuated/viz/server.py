"""The meshcat server process, pinned to 127.0.0.1, and the window that talks to it over ZeroMQ.

``start_server`` runs meshcat's ZeroMQ/web-socket bridge as a child process with both its web
page and its ZeroMQ socket bound to the loopback interface only; the child exits by itself when
the process that started it dies. ``ServerWindow`` sends meshcat commands to it with timeouts.
``stop_server`` ends it (idempotent, never raises at exit).
"""

from __future__ import annotations

import contextlib
import os
import selectors
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from ..exceptions import ViewerError

INSTALL_HINT = 'the viewer needs meshcat (a dependency of underactuated): pip install "meshcat>=0.3.2"'

_SERVER_SCRIPT = r"""
import os, sys
import tornado.ioloop
from meshcat.servers import zmqserver as z

class LoopbackBridge(z.ZMQWebSocketBridge):
    # meshcat 0.3.2 binds its ZeroMQ socket to the host given here but calls app.listen(port)
    # for the web server, which listens on every interface: pin that to the loopback too.
    def make_app(self):
        app = super().make_app()
        listen = app.listen
        app.listen = lambda port, **kw: listen(port, address="127.0.0.1", **kw)
        return app

parent = int(sys.argv[1])
bridge = LoopbackBridge(host="127.0.0.1")
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)

def watch_parent():
    if os.getppid() != parent:  # the process that started us is gone: leave no orphan server
        bridge.ioloop.stop()

tornado.ioloop.PeriodicCallback(watch_parent, 1000).start()
bridge.run()
"""


def require_meshcat():
    """Import meshcat (with its ``animation`` and ``geometry`` modules); return the package.

    Raises:
        ViewerError: meshcat is not installed.
    """
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
    except ImportError as exc:  # pragma: no cover - meshcat is a hard dependency
        raise ViewerError(f"{INSTALL_HINT} ({exc})") from exc
    return meshcat


class ServerWindow:
    """A meshcat window speaking to our server over ZeroMQ, with timeouts and a lock.

    (meshcat's own ``ViewerWindow`` waits forever for a dead server, leaks its first socket and
    has no ``close``.)

    Args:
        zmq_url: the server's ZeroMQ address, ``tcp://127.0.0.1:PORT``.
        web_url: the server's web page, ``http://127.0.0.1:PORT/static/``.
        timeout: seconds to wait for each send and reply.
    """

    def __init__(self, zmq_url: str, web_url: str, timeout: float):
        import zmq

        self._zmq = zmq
        self.zmq_url, self.web_url = zmq_url, web_url
        self.timeout = timeout
        self.context = zmq.Context()
        self.lock = threading.Lock()
        self.socket = self._connect()

    def _connect(self):
        zmq = self._zmq
        sock = self.context.socket(zmq.REQ)
        sock.setsockopt(zmq.LINGER, 0)
        sock.setsockopt(zmq.RCVTIMEO, int(self.timeout * 1000))
        sock.setsockopt(zmq.SNDTIMEO, int(self.timeout * 1000))
        sock.connect(self.zmq_url)
        return sock

    def _request(self, frames: list[bytes]) -> bytes:
        with self.lock:
            if self.socket is None:
                raise ViewerError("the viewer is closed")
            try:
                self.socket.send_multipart(frames)
                return self.socket.recv()
            except self._zmq.Again:
                self.socket.close(0)  # a REQ socket that missed its reply cannot be reused
                self.socket = self._connect()
                raise ViewerError(
                    f"the meshcat server at {self.zmq_url} did not answer within {self.timeout:g} s"
                ) from None

    def send(self, command) -> None:
        """Send one meshcat command (``SetObject``, ``SetTransform``, ...) and wait for the ack."""
        import umsgpack

        data = command.lower()
        self._request([data["type"].encode(), data["path"].encode(), umsgpack.packb(data)])

    def get_scene(self) -> str:
        """The server's current scene as meshcat's static HTML."""
        return self._request([b"get_scene"]).decode("utf-8")

    def get_image(self):
        raise ViewerError("capturing an image needs a browser connected to the viewer; use export_html")

    def close(self) -> None:
        """Close the socket and the ZeroMQ context (the server keeps running)."""
        with self.lock:
            if self.socket is not None:
                self.socket.close(0)
                self.socket = None
        self.context.term()


def start_server(timeout: float) -> tuple[subprocess.Popen, str, str, Path]:
    """Start the loopback-only meshcat server.

    Args:
        timeout: seconds to wait for the server to print its two addresses.

    Returns:
        ``(process, zmq_url, web_url, log path)``; the log holds the server's stderr.

    Raises:
        ViewerError: the server exited or did not start in time, or is not on 127.0.0.1.
    """
    log = Path(tempfile.mkstemp(prefix="underactuated-meshcat-", suffix=".log")[1])
    with open(log, "wb") as err:
        proc = subprocess.Popen(
            [sys.executable, "-u", "-c", _SERVER_SCRIPT, str(os.getpid())],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=err,
            start_new_session=True,  # a notebook's cell interrupt must not kill it
        )
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout
    assert proc.stdout is not None
    fd, buf = proc.stdout.fileno(), b""
    try:
        with selectors.DefaultSelector() as sel:
            sel.register(fd, selectors.EVENT_READ)
            while len(urls) < 2:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                if not sel.select(min(left, 0.2)):
                    if proc.poll() is not None:
                        break
                    continue
                chunk = os.read(fd, 4096)  # raw reads: a buffered readline could hold the 2nd line
                if not chunk:
                    break
                buf += chunk
                *lines, buf = buf.split(b"\n")
                for line in lines:
                    key, _, value = line.decode("utf-8", "replace").strip().partition("=")
                    if key in ("zmq_url", "web_url"):
                        urls[key] = value
    except BaseException:
        stop_server(proc, log)
        raise
    if len(urls) < 2:
        detail = log.read_text(errors="replace")[-2000:] if log.exists() else ""
        code = proc.poll()
        stop_server(proc, log)
        why = f"exited with code {code}" if code is not None else f"did not start within {timeout:g} s"
        raise ViewerError(f"the meshcat server {why}; {INSTALL_HINT}\n{detail}".rstrip())
    for key in ("zmq_url", "web_url"):
        if "127.0.0.1" not in urls.get(key, ""):  # pragma: no cover - guarded by the script
            stop_server(proc, log)
            raise ViewerError(f"the meshcat server is not on the loopback interface: {urls}")
    return proc, urls["zmq_url"], urls["web_url"], log


def stop_server(proc: subprocess.Popen, log: Path | None = None, window: ServerWindow | None = None) -> None:
    """Close ``window``, terminate the server (kill it after 5 s) and delete its ``log``."""
    if window is not None:
        with contextlib.suppress(Exception):  # closing must not fail at exit
            window.close()
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:  # pragma: no cover
            proc.kill()
            proc.wait(timeout=5)
    if proc.stdout is not None:
        proc.stdout.close()
    if log is not None:
        with contextlib.suppress(OSError):
            log.unlink()
