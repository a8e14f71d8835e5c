"""A meshcat server that listens on the loopback interface only.

meshcat 0.3.2's ``meshcat.servers.zmqserver`` has no ``--host`` option. Its
``ZMQWebSocketBridge(host="127.0.0.1")`` binds the ZeroMQ socket to ``host``, but
the Tornado web server (the page and its websocket) is started with
``app.listen(port)``, whose address ``""`` means *every* interface, IPv4 and
IPv6. :class:`LoopbackBridge` keeps meshcat's bridge as it is and only gives it
an application whose ``listen`` binds ``127.0.0.1``; both sockets are then on
loopback. :func:`start_server` runs it as ``python -m gripwalk.viz.server`` in a
child process, as meshcat does with its own server.

Run ``python -m gripwalk.viz.server`` to start one by hand; it prints
``zmq_url=...`` and ``web_url=...``.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import subprocess
import sys
import threading
from dataclasses import dataclass, field

from gripwalk.errors import GripwalkError

#: The only address the viewer's server binds.
LOOPBACK = "127.0.0.1"
#: Seconds to wait for the server process to report its URLs.
START_TIMEOUT = 30.0


class ViewerError(GripwalkError):
    """The meshcat server could not be started or reached."""


def _bridge_class():
    """meshcat's bridge with a loopback-only web server (imports tornado lazily)."""
    import tornado.web
    from meshcat.servers import zmqserver

    class LoopbackApplication(tornado.web.Application):
        def listen(self, port, address=LOOPBACK, **kwargs):  # noqa: D401 - tornado's API
            """Listen on ``127.0.0.1`` whatever address is asked for."""
            return super().listen(port, address=LOOPBACK, **kwargs)

    class LoopbackBridge(zmqserver.ZMQWebSocketBridge):
        def __init__(self, zmq_url=None, port=None):
            super().__init__(zmq_url=zmq_url, host=LOOPBACK, port=port)

        def make_app(self):
            return LoopbackApplication(
                [
                    (
                        r"/static/(.*)",
                        zmqserver.StaticFileHandlerNoCache,
                        {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML},
                    ),
                    (r"/", zmqserver.WebSocketHandler, {"bridge": self}),
                ]
            )

    return LoopbackBridge


@dataclass
class ServerProcess:
    """A running loopback meshcat server.

    Attributes:
        process: the child process.
        zmq_url: where the Python side sends commands (``tcp://127.0.0.1:PORT``).
        web_url: the page to open (``http://127.0.0.1:PORT/static/``).
    """

    process: subprocess.Popen
    zmq_url: str
    web_url: str
    _drain: list[threading.Thread] = field(default_factory=list, repr=False)

    @property
    def pid(self) -> int:
        """The server's process id."""
        return self.process.pid

    @property
    def web_port(self) -> int:
        """TCP port of the web server."""
        return int(self.web_url.split(":")[2].split("/")[0])

    @property
    def zmq_port(self) -> int:
        """TCP port of the ZeroMQ socket."""
        return int(self.zmq_url.rsplit(":", 1)[1])

    def running(self) -> bool:
        """Whether the server process is alive."""
        return self.process.poll() is None

    def close(self) -> None:
        """Stop the server process (idempotent)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        for stream in (self.process.stdout, self.process.stderr):
            if stream is not None:
                stream.close()


def start_server(timeout: float = START_TIMEOUT) -> ServerProcess:
    """Start a loopback meshcat server in a child process.

    Args:
        timeout: seconds to wait for it to report its URLs.

    Raises:
        ViewerError: the process exited or said nothing in time.
    """
    args = [sys.executable, "-u", "-m", "gripwalk.viz.server"]
    process = subprocess.Popen(
        args,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=dict(os.environ),
        start_new_session=True,  # a Ctrl-C in a notebook does not kill the server
    )
    lines: list[str] = []

    def read() -> None:
        for raw in process.stdout:
            lines.append(raw.decode("utf-8", "replace").strip())
            if any(line.startswith("web_url=") for line in lines):
                return

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(timeout)
    urls = dict(line.split("=", 1) for line in lines if "=" in line)
    if "zmq_url" not in urls or "web_url" not in urls:
        process.kill()
        _, err = process.communicate()
        raise ViewerError(
            f"the meshcat server did not start within {timeout:g} s "
            f"(exit code {process.poll()}): {err.decode('utf-8', 'replace')[-500:]}"
        )
    server = ServerProcess(process, urls["zmq_url"], urls["web_url"])
    # keep reading its output so that a full pipe never blocks it
    for stream in (process.stdout, process.stderr):
        drain = threading.Thread(target=_discard, args=(stream,), daemon=True)
        drain.start()
        server._drain.append(drain)
    atexit.register(server.close)
    return server


def _discard(stream) -> None:
    with contextlib.suppress(OSError, ValueError):
        for _ in stream:
            pass


def main() -> None:
    """Serve the meshcat page on 127.0.0.1 and print the two URLs."""
    bridge = _bridge_class()()
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


if __name__ == "__main__":
    main()
