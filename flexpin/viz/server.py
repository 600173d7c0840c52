"""A live meshcat viewer that listens on 127.0.0.1 only.

meshcat 0.3.2's own server (``meshcat.Visualizer()`` / ``meshcat-server``) binds its
ZeroMQ socket to ``tcp://127.0.0.1`` but starts its web server with tornado's
``app.listen(port)``, which listens on **every** interface (0.0.0.0 and ::): anyone
on the network could watch, or drive, the viewer. :class:`LiveViewer` runs meshcat's
own bridge (:class:`meshcat.servers.zmqserver.ZMQWebSocketBridge`, its websocket and
file handlers unchanged) in a background thread, with both sockets bound explicitly
to 127.0.0.1: the web server through ``tornado.netutil.bind_sockets(port,
address="127.0.0.1")``, ZeroMQ through ``bind_to_random_port("tcp://127.0.0.1")``.
Drawing commands go through an ordinary ``meshcat.Visualizer(zmq_url=...)``.
"""

from __future__ import annotations

import asyncio
import contextlib
import io
import socket
import threading
import time
from collections.abc import Sequence
from typing import Any

import meshcat
import tornado.httpserver
import tornado.ioloop
import tornado.netutil
import tornado.web
import zmq
from meshcat.servers.tree import SceneTree
from meshcat.servers.zmqserver import (
    VIEWER_HTML,
    VIEWER_ROOT,
    StaticFileHandlerNoCache,
    WebSocketHandler,
    ZMQWebSocketBridge,
)
from zmq.eventloop.zmqstream import ZMQStream

from flexpin.exceptions import ViewerError
from flexpin.viz.page import page_html

__all__ = ["HOST", "LiveViewer"]

#: The only address the live viewer listens on.
HOST = "127.0.0.1"
#: Ports tried when none is given (meshcat's default range start).
DEFAULT_PORTS = range(7000, 7100)
_START_TIMEOUT = 10.0  # [s]


class _PageHandler(tornado.web.RequestHandler):
    """Serves flexpin's viewer page (title and caption) at ``/static/``."""

    def initialize(self, page: str) -> None:
        self.page = page

    def get(self) -> None:
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.set_header("Cache-Control", "no-store")
        self.write(self.page)


class _QuietWebSocket(WebSocketHandler):  # type: ignore[misc]
    """meshcat's websocket handler without its prints on every connection."""

    def open(self) -> None:
        self.bridge.websocket_pool.add(self)
        self.bridge.send_scene(self)

    def on_close(self) -> None:
        self.bridge.websocket_pool.discard(self)


class _LocalBridge(ZMQWebSocketBridge):  # type: ignore[misc]
    """meshcat's websocket bridge with every socket bound to 127.0.0.1.

    Must be built in the thread whose event loop runs it.
    """

    def __init__(self, port: int, page: str) -> None:  # replaces the base __init__
        self.host = HOST
        self.page = page
        self.websocket_pool: set[Any] = set()
        self.tree = SceneTree()
        self.app = self.make_app()
        self.ioloop = tornado.ioloop.IOLoop.current()
        self.zmq_socket = self.context.socket(zmq.REP)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)
        zmq_port = self.zmq_socket.bind_to_random_port(f"tcp://{HOST}")
        self.zmq_url = f"tcp://{HOST}:{zmq_port}"
        self.zmq_stream = ZMQStream(self.zmq_socket)
        self.zmq_stream.on_recv(self.handle_zmq)
        try:
            self.sockets = tornado.netutil.bind_sockets(port, address=HOST, family=socket.AF_INET)
        except OSError:
            self.zmq_stream.close()
            raise
        self.http = tornado.httpserver.HTTPServer(self.app)
        self.http.add_sockets(self.sockets)
        self.fileserver_port = int(self.sockets[0].getsockname()[1])
        self.web_url = f"http://{HOST}:{self.fileserver_port}/static/"

    def make_app(self) -> tornado.web.Application:
        return tornado.web.Application(
            [
                (r"/static/", _PageHandler, {"page": self.page}),
                (
                    r"/static/(.*)",
                    StaticFileHandlerNoCache,
                    {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML},
                ),
                (r"/", _QuietWebSocket, {"bridge": self}),
            ],
            log_function=lambda handler: None,  # no access log on the terminal
        )

    def shutdown(self) -> None:
        self.http.stop()
        for ws in list(self.websocket_pool):
            ws.close()
        self.zmq_stream.close()


class LiveViewer:
    """A meshcat server on 127.0.0.1 and a visualizer connected to it.

    Use as a context manager (or call :meth:`close`)::

        with LiveViewer(title="planar_5r") as viewer:
            print(viewer.url)
            vis = viewer.vis  # a meshcat.Visualizer

    Args:
        port: Web port; ``None`` tries 7000-7099, ``0`` takes any free port.
        title: Page title.
        caption: Caption lines shown over the scene.

    Raises:
        ViewerError: The port is in use (or no port of 7000-7099 is free), or the
            server does not start.
    """

    def __init__(
        self, port: int | None = None, title: str = "flexpin", caption: Sequence[str] = ()
    ) -> None:
        self._page = page_html(title, caption, inline_js=False, connect=True)
        self._bridge: _LocalBridge | None = None
        self._error: BaseException | None = None
        self._ready = threading.Event()
        ports = list(DEFAULT_PORTS) if port is None else [int(port)]
        for i, p in enumerate(ports):
            self._start(p)
            if self._bridge is not None:
                break
            last = i == len(ports) - 1
            if not (isinstance(self._error, OSError) and port is None and not last):
                self._raise(port, p)
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL itself
            self.vis = meshcat.Visualizer(zmq_url=self.zmq_url)

    def _start(self, port: int) -> None:
        self._ready.clear()
        self._error = None
        self._thread = threading.Thread(
            target=self._serve, args=(port,), name="flexpin-meshcat", daemon=True
        )
        self._thread.start()
        if not self._ready.wait(_START_TIMEOUT):
            self._error = TimeoutError(f"no answer within {_START_TIMEOUT} s")

    def _raise(self, port: int | None, tried: int) -> None:
        e = self._error
        if isinstance(e, OSError) and port is None:
            raise ViewerError(
                f"no free port in {DEFAULT_PORTS.start}-{DEFAULT_PORTS.stop - 1} on {HOST} "
                f"for the viewer; pass --port PORT (0 for any free port)"
            ) from None
        if isinstance(e, OSError):
            raise ViewerError(
                f"cannot listen on {HOST}:{tried}: {e.strerror or e} (is another viewer or "
                f"meshcat-server running?); choose another --port, or --port 0 for any "
                f"free port"
            ) from None
        raise ViewerError(f"the viewer server did not start on {HOST}:{tried}: {e}") from None

    def _serve(self, port: int) -> None:
        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        try:
            bridge = _LocalBridge(port, self._page)
        except (OSError, zmq.ZMQError) as e:
            self._error = e
            self._ready.set()
            loop.close()
            return
        self._bridge = bridge
        self._ready.set()
        try:
            bridge.ioloop.start()
        finally:
            bridge.shutdown()
            loop.run_until_complete(asyncio.sleep(0))
            loop.close()

    @property
    def url(self) -> str:
        """The page to open in a browser (``http://127.0.0.1:<port>/static/``)."""
        assert self._bridge is not None
        return str(self._bridge.web_url)

    @property
    def zmq_url(self) -> str:
        """Where drawing commands go (``tcp://127.0.0.1:<port>``)."""
        assert self._bridge is not None
        return str(self._bridge.zmq_url)

    def addresses(self) -> list[tuple[str, int]]:
        """``(host, port)`` of every socket the server listens on."""
        assert self._bridge is not None
        out = [(str(s.getsockname()[0]), int(s.getsockname()[1])) for s in self._bridge.sockets]
        endpoint = self._bridge.zmq_socket.getsockopt(zmq.LAST_ENDPOINT).decode()
        host, _, zport = endpoint.rpartition(":")
        out.append((host.removeprefix("tcp://"), int(zport)))
        return out

    @property
    def n_browsers(self) -> int:
        """Browsers currently connected."""
        return 0 if self._bridge is None else len(self._bridge.websocket_pool)

    def wait_for_browser(self, timeout: float | None = None) -> bool:
        """Block until a browser connects; ``False`` on timeout [s]."""
        t_end = None if timeout is None else time.monotonic() + timeout
        while self.n_browsers == 0:
            if t_end is not None and time.monotonic() > t_end:
                return False
            time.sleep(0.05)
        return True

    def close(self) -> None:
        """Stop the server and disconnect."""
        with contextlib.suppress(Exception):
            self.vis.window.zmq_socket.close(linger=0)
        bridge, self._bridge = self._bridge, None
        if bridge is not None:
            bridge.ioloop.add_callback(bridge.ioloop.stop)
            self._thread.join(_START_TIMEOUT)

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
