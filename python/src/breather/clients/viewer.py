"""``breather view``: a reference viewer, a web page that draws what a mirror sends.

One asyncio process listens for a mirror on a UDP port (``b.addClient(NetAddr("127.0.0.1",
P))`` in sclang) and serves, on an HTTP port, one page (``web/index.html``, ``viewer.js``,
``viewer.css``, shipped in the package) and a WebSocket at ``/ws``. Every mirror message it
reads (``breather.clients.mirror``) goes to every page at once as one JSON text, the record of
``Received.as_dict``: ``{"kind": "frame", "name": "ada", "tag": 1767000000.25, "arrived":
..., "counter": ..., "lung": ..., "state": "expiration"}``, ``{"kind": "group", ...,
"spoken": ...}``... ``tag`` is the OSC time tag in Unix seconds, null for a plain message.

**Time tags.** The page holds each frame and event until its tag, on its own clock. It
learns the offset between this process's clock (``time.time()``) and its own
(``performance.timeOrigin + performance.now()``) NTP-style: it sends ``{"kind": "ping",
"t": <its ms>}``, the viewer answers ``{"kind": "pong", "t": ..., "server": <Unix s>}``,
and the page takes offset = server − (t + now) / 2 from the answer with the shortest round
trip (pings at connection, then every 2 s). A tag maps to ``tag − offset`` on the page's
clock; a message without a tag is shown at once, as one whose tag has passed. A tag
more than 2 s ahead is taken for a clock fault and shown at once (counted in
``window.breather.stats``). The frames drawn are presented by requestAnimationFrame: a
frame shows at the first display refresh after its tag, at most one refresh (16.7 ms at
60 Hz) late; of several frames due in one refresh only the last is drawn.

**Bad input** — datagrams that are not OSC, unknown addresses, bad names or arguments, too
many characters (MAX_CHARACTERS), WebSocket messages other than pings — is dropped with a
log line (``mirror.Complaints``: at most one line per kind every 5 s). Nothing is ever run:
the page puts names and text into the drawing as text, never as markup. The HTTP side
serves only ASSETS (anything else is 404), only to a Host header naming this viewer when it
listens on loopback, and accepts a WebSocket only from its own page's origin (or from a
client that sends no Origin, such as a script): ``loopback_http.origin_allowed``.

**A page that stops reading** misses frames (each supersedes the last) once it is
``loopback_http.SUPERSEDED_BACKLOG`` bytes behind, still gets the events, and is cut off, with a
log line, past ``MAX_BACKLOG``: memory stays bounded whatever the pages do. On SIGTERM the
pages with a backlog are cut off at once and the others closed within ``CLOSE_TIMEOUT``.
"""

from __future__ import annotations

import asyncio
import http
import json
import logging
import math
import time
from collections.abc import Callable
from importlib import resources
from typing import Any

from websockets.asyncio.server import ServerConnection, serve
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from breather import __version__
from breather.clients.loopback_http import (
    CLOSE_TIMEOUT,
    TEXT,
    abort_behind,
    host_allowed,
    origin_allowed,
    response,
    run_until_signalled,
    send_bounded,
)
from breather.clients.mirror import Complaints, Handshakes, Problem, Received, listen_socket, read_datagram

log = logging.getLogger("breather.view")

# path -> (file in breather/clients/web, content type)
ASSETS: dict[str, tuple[str, str]] = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/index.html": ("index.html", "text/html; charset=utf-8"),
    "/viewer.js": ("viewer.js", "text/javascript; charset=utf-8"),
    "/viewer.css": ("viewer.css", "text/css; charset=utf-8"),
}
SOCKET_PATH = "/ws"
MAX_CHARACTERS = 16  # characters drawn at once; the frames of more are dropped, with a log line
MAX_INCOMING = 1024  # bytes of a WebSocket message from a page (only pings are expected)
HEADERS = {
    "Content-Security-Policy": "default-src 'self'; connect-src 'self'; img-src 'self' data:; "
                               "frame-ancestors 'none'; base-uri 'none'; form-action 'none'",
}


def load_assets() -> dict[str, bytes]:
    folder = resources.files("breather.clients") / "web"
    return {name: (folder / name).read_bytes() for name in {file for file, _ in ASSETS.values()}}


class _OscProtocol(asyncio.DatagramProtocol):
    def __init__(self, viewer: Viewer):
        self.viewer = viewer

    def datagram_received(self, data: bytes, addr: tuple[str | Any, int]) -> None:
        self.viewer.take(data, (str(addr[0]), int(addr[1])))

    def error_received(self, exc: Exception) -> None:  # e.g. ICMP unreachable after a handshake
        log.debug("OSC socket: %s", exc)


class Viewer:
    """The viewer's two sockets; `run` serves until `stop` is set."""

    def __init__(self, osc_host: str = "127.0.0.1", osc_port: int = 9000, http_host: str = "127.0.0.1",
                 http_port: int = 8090):
        self.osc_host, self.osc_port = osc_host, osc_port
        self.http_host, self.http_port = http_host, http_port
        self.assets = load_assets()
        self.clients: set[ServerConnection] = set()
        self.latest: dict[str, dict[str, str]] = {}  # name -> kind -> its last message, for a page that joins
        self.complaints = Complaints(log)
        self.handshakes = Handshakes()
        self.transport: asyncio.DatagramTransport | None = None
        self.received = 0
        self.skipped = 0  # messages not sent to a page that was behind (or cut off)

    # The mirror's side.
    def take(self, data: bytes, sender: tuple[str, int]) -> None:
        records, problems = read_datagram(data)
        for problem in problems:
            self.complaints(problem, sender)
        for record in records:
            if record.name not in self.latest and len(self.latest) >= MAX_CHARACTERS:
                self.complaints(Problem("too-many-characters", f"more than {MAX_CHARACTERS} characters: "
                                        f"{record.name[:64]!r} is not drawn"), sender)
                continue
            self.forward(record)
            ask = self.handshakes.request_for(record, sender, self.osc_port)
            if ask is not None and self.transport is not None:
                self.transport.sendto(ask, sender)

    def forward(self, record: Received) -> None:
        self.received += 1
        text = json.dumps(record.as_dict(), ensure_ascii=False, allow_nan=False)
        self.latest.setdefault(record.name, {})[record.kind] = text
        self.skipped += send_bounded(self.clients, text, record.kind == "frame", log)

    # The page's side.
    def allowed_host(self, host: str | None) -> bool:
        return host_allowed(self.http_host, self.http_port, host)

    def process_request(self, connection: ServerConnection, request: Request) -> Response | None:
        path = request.path.partition("?")[0]
        host = request.headers.get("Host")
        if not self.allowed_host(host):
            log.warning("refused a request for %r naming the host %r", path[:80], (host or "")[:80])
            return self.respond(connection, http.HTTPStatus.FORBIDDEN, b"Forbidden\n", TEXT)
        if path == SOCKET_PATH:
            origin = request.headers.get("Origin")
            if not origin_allowed(host, origin):
                log.warning("refused a WebSocket from the origin %r", (origin or "")[:80])
                return self.respond(connection, http.HTTPStatus.FORBIDDEN, b"Forbidden\n",
                                    TEXT)
            return None  # the WebSocket handshake goes on
        asset = ASSETS.get(path)
        if asset is None:
            log.info("404 for %r", path[:80])
            return self.respond(connection, http.HTTPStatus.NOT_FOUND, b"Not found\n", TEXT)
        name, content_type = asset
        return self.respond(connection, http.HTTPStatus.OK, self.assets[name], content_type)

    @staticmethod
    def respond(connection: ServerConnection, status: http.HTTPStatus, body: bytes, content_type: str) -> Response:
        return response(status, body, content_type, HEADERS)

    def hello(self) -> str:
        return json.dumps({"kind": "hello", "version": __version__, "osc": f"{self.osc_host}:{self.osc_port}",
                           "server": time.time()})

    async def page(self, connection: ServerConnection) -> None:
        self.clients.add(connection)
        try:
            await connection.send(self.hello())
            for kinds in list(self.latest.values()):
                for text in list(kinds.values()):
                    await connection.send(text)
            async for message in connection:
                reply = self.answer(message)
                if reply is not None:
                    await connection.send(reply)
        except ConnectionClosed:
            pass
        finally:
            self.clients.discard(connection)

    def answer(self, message: str | bytes) -> str | None:
        """The pong to a page's ping; anything else is ignored, with a log line."""
        try:
            asked = json.loads(message) if isinstance(message, str) else None
        except json.JSONDecodeError:
            asked = None
        t = asked.get("t") if isinstance(asked, dict) and asked.get("kind") == "ping" else None
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
            self.complaints(Problem("bad-websocket-message", "a page sent something other than a ping"))
            return None
        return json.dumps({"kind": "pong", "t": t, "server": time.time()})

    async def run(self, stop: asyncio.Event, started: Callable[[Viewer], None] | None = None) -> None:
        loop = asyncio.get_running_loop()
        transport, _ = await loop.create_datagram_endpoint(lambda: _OscProtocol(self),
                                                           sock=listen_socket(self.osc_host, self.osc_port))
        self.transport = transport
        self.osc_port = transport.get_extra_info("sockname")[1]
        try:
            async with serve(self.page, self.http_host, self.http_port, process_request=self.process_request,
                             max_size=MAX_INCOMING, ping_interval=20, close_timeout=CLOSE_TIMEOUT,
                             logger=log) as server:
                self.http_port = next(iter(server.sockets)).getsockname()[1]
                if started is not None:
                    started(self)
                await stop.wait()
                abort_behind(self.clients)
        finally:
            transport.close()

    @property
    def url(self) -> str:
        host = f"[{self.http_host}]" if ":" in self.http_host else self.http_host
        return f"http://{host}:{self.http_port}/"


def view(osc_host: str, osc_port: int, http_host: str, http_port: int,
         started: Callable[[Viewer], None] | None = None) -> None:
    """Serve until SIGINT or SIGTERM. Raises OSError when a port cannot be had."""
    viewer = Viewer(osc_host, osc_port, http_host, http_port)
    run_until_signalled(lambda stop: viewer.run(stop, started))
