"""meshcat's zmq server in a child process, bound to loopback, always stopped.

The scene is sent to meshcat's own ``zmqserver`` and ``static_html()`` asks it for the page; no
browser is involved, and nothing here waits for one (``capture_image()`` would wait forever).
The child listens on 127.0.0.1 only, on free ports, in its own session, and is killed on every
exit path: leaving the ``with`` block for any reason (return, exception, ``KeyboardInterrupt``),
interpreter exit (:mod:`atexit`), and the death of this process (the kernel's parent-death signal
on Linux).
"""

from __future__ import annotations

import atexit
import contextlib
import importlib.util
import os
import select
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["MeshcatServer", "ZmqWindow", "import_meshcat"]

_HINT = "the HTML export needs meshcat: pip install 'elregion[viz]'"
_START_TIMEOUT = 30.0  # [s] for the meshcat server to start
_REPLY_TIMEOUT = 120.0  # [s] for the server to answer one command
_SERVER_MARKER = "elregion-meshcat-zmqserver"  # in the child's argv, to recognise it

# Runs in the child process. It starts meshcat's own server (meshcat.servers.zmqserver.main) with
# three changes: the HTTP file server listens on 127.0.0.1 only (meshcat 0.3.2 binds it to every
# interface), the child asks the kernel to kill it when its parent dies (Linux prctl), so even a
# SIGKILLed exporter leaves no server behind, and IPython is not imported.
_LAUNCHER = r"""
import ctypes, os, signal, socket, sys, types
zmq_url, parent = sys.argv[1], int(sys.argv[2])
try:
    ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
except (AttributeError, OSError):
    pass
if os.getppid() != parent:
    sys.exit(3)
# meshcat/__init__ imports IPython.display for notebook output, which the server never uses;
# a stand-in halves the start-up time (0.67 -> 0.32 s).
display = types.ModuleType("IPython.display")
display.HTML = None
sys.modules.setdefault("IPython", types.ModuleType("IPython"))
sys.modules.setdefault("IPython.display", display)
import tornado.web
import meshcat.servers.zmqserver as zmqserver
_listen = tornado.web.Application.listen
def _listen_loopback(self, port, address="127.0.0.1", **kwargs):
    return _listen(self, port, address, **kwargs)
tornado.web.Application.listen = _listen_loopback
with socket.socket() as s:
    s.bind(("127.0.0.1", 0))
    zmqserver.DEFAULT_FILESERVER_PORT = s.getsockname()[1]
sys.argv = [sys.argv[0], "--zmq-url", zmq_url]
zmqserver.main()
"""


def import_meshcat() -> Any:
    """The meshcat package with the submodules the export uses.

    Raises:
        ImportError: meshcat is not installed; the message names the extra that brings it.
    """
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
    except ImportError as e:
        raise ImportError(_HINT) from e
    return meshcat


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class ZmqWindow:
    """The part of meshcat's ``ViewerWindow`` that the export uses, with timeouts.

    meshcat's own window blocks forever on a dead server and prints the viewer URL; this one
    raises ``RuntimeError`` when the server process has exited or after ``timeout`` seconds
    without an answer, and prints nothing.
    """

    def __init__(self, zmq_url: str, timeout: float, alive: Callable[[], bool]) -> None:
        import zmq

        self._zmq = zmq
        self._context = zmq.Context()
        self._socket = self._context.socket(zmq.REQ)
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.setsockopt(zmq.SNDTIMEO, int(timeout * 1000))
        self._socket.connect(zmq_url)
        self._timeout = timeout
        self._alive = alive

    def _reply(self) -> bytes:
        deadline = time.monotonic() + self._timeout
        while not self._socket.poll(200):  # short polls: Ctrl-C and a dead server are seen
            if not self._alive():
                raise RuntimeError("the meshcat server exited while building the scene")
            if time.monotonic() > deadline:
                raise RuntimeError(f"the meshcat server did not answer within {self._timeout:g} s")
        return bytes(self._socket.recv())

    def send(self, command: Any) -> None:
        """Send one meshcat command (an object with ``lower()``) and wait for the server's ok."""
        import umsgpack

        data = command.lower()
        self._socket.send_multipart(
            [data["type"].encode("utf-8"), data["path"].encode("utf-8"), umsgpack.packb(data)]
        )
        reply = self._reply()
        if reply != b"ok":
            raise RuntimeError(f"the meshcat server refused {data['type']!r}: {reply[:200]!r}")

    def get_scene(self) -> str:
        """The static HTML page of the scene, as ``Visualizer.static_html()`` asks for it."""
        self._socket.send(b"get_scene")
        return self._reply().decode("utf-8")

    def close(self) -> None:
        """Close the socket and its context (no lingering messages)."""
        self._socket.close(linger=0)
        self._context.term()


class MeshcatServer:
    """meshcat's zmq server in a child process, for the duration of a ``with`` block.

    The child runs ``meshcat.servers.zmqserver`` bound to 127.0.0.1 on free ports, in its own
    session (so a Ctrl-C in the terminal reaches only this process, which then kills it). It is
    SIGKILLed with its whole process group when the block is left for any reason, at interpreter
    exit if that has not happened, and by the kernel if this process dies (Linux).
    """

    def __init__(self, start_timeout: float = _START_TIMEOUT) -> None:
        self._start_timeout = start_timeout
        self._proc: subprocess.Popen[bytes] | None = None
        self._stderr: Any = None
        self._zmq_url = ""
        self.window: ZmqWindow | None = None

    def __enter__(self) -> MeshcatServer:
        try:
            self._launch()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.stop()

    @property
    def pid(self) -> int | None:
        """The child's process id while it is running, else None."""
        return self._proc.pid if self._alive() and self._proc is not None else None

    def _launch(self) -> None:
        """Start the child without waiting: it boots while the caller imports meshcat."""
        spec = importlib.util.find_spec("meshcat")  # locates meshcat without importing it
        if spec is None or spec.origin is None:
            raise ImportError(_HINT)
        env = dict(os.environ)
        site = str(Path(spec.origin).resolve().parents[1])
        env["PYTHONPATH"] = os.pathsep.join(p for p in (site, env.get("PYTHONPATH")) if p)
        self._zmq_url = f"tcp://127.0.0.1:{_free_port()}"
        self._stderr = tempfile.TemporaryFile()
        atexit.register(self.stop)
        args = [sys.executable, "-u", "-c", _LAUNCHER, self._zmq_url, str(os.getpid())]
        self._proc = subprocess.Popen(
            [*args, _SERVER_MARKER],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=self._stderr,
            env=env,
            start_new_session=True,
        )

    def connect(self) -> ZmqWindow:
        """Wait until the server listens and connect to it.

        A free port can be taken between probing and binding: then the server is started again
        on another one (three attempts).

        Raises:
            RuntimeError: The server exited or did not start within the timeout.
        """
        for attempt in range(3):
            if self._wait_ready():
                self.window = ZmqWindow(self._zmq_url, _REPLY_TIMEOUT, self._alive)
                return self.window
            error = self._stderr_tail()
            self.stop()
            if "Address already in use" not in error or attempt == 2:
                raise RuntimeError(f"the meshcat server did not start: {error or 'no output'}")
            self._launch()
        raise AssertionError("unreachable")  # pragma: no cover

    def _alive(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    def _wait_ready(self) -> bool:
        """Wait for the server's ``zmq_url=`` line; False if it exits or takes too long."""
        if self._proc is None or self._proc.stdout is None:
            return False
        out = self._proc.stdout.fileno()
        deadline = time.monotonic() + self._start_timeout
        seen = b""
        while b"zmq_url=" not in seen:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            ready, _, _ = select.select([out], [], [], remaining)
            if ready:
                chunk = os.read(out, 4096)
                if not chunk:  # EOF: the server exited
                    return False
                seen += chunk
        return True

    def _stderr_tail(self) -> str:
        if self._stderr is None:
            return ""
        self._stderr.seek(0)
        lines = self._stderr.read().decode("utf-8", "replace").strip().splitlines()
        return lines[-1] if lines else ""

    def stop(self) -> None:
        """Kill the server and its process group; safe to call more than once."""
        window, self.window = self.window, None
        if window is not None:
            with contextlib.suppress(Exception):
                window.close()
        proc, self._proc = self._proc, None
        if proc is not None:
            # SIGKILL first: the server holds nothing worth a graceful stop, and a second
            # KeyboardInterrupt during a polite wait must not leave it running.
            with contextlib.suppress(ProcessLookupError, PermissionError):
                if hasattr(os, "killpg"):
                    os.killpg(proc.pid, signal.SIGKILL)
                else:  # pragma: no cover - Windows
                    proc.kill()
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=10)
            if proc.stdout is not None:
                proc.stdout.close()
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None
        atexit.unregister(self.stop)
