"""``breather oscquery``: one character's address space over OSCQuery, on sclang's behalf.

SuperCollider cannot serve HTTP or mDNS, so ``b.publish(port, format)`` in sclang
(``BreatherOSCQuery.sc``) writes a description of one mirror client (``oscquery_tree``),
starts this process on it, and adds it as a client of the character's mirror in that
format, on the same port number over UDP. One asyncio process then:

- **listens** on UDP ``port`` for the mirror, from the character's sclang only (127.0.0.1 at
  the description's ``oscPort``), and keeps the latest message of each method of the tree,
  with its time tag; anything else is dropped with a log line (``mirror.Complaints``);
- **serves** on TCP ``port`` the OSCQuery HTTP API: ``GET /path`` gives the node (its
  ``VALUE`` the latest arguments received), ``GET /path?ATTRIBUTE`` one attribute,
  ``GET /?HOST_INFO`` the host info. An unknown path is 404, an unknown attribute 400,
  an attribute the node has not (yet) 204, each with a message;
- **streams** over a WebSocket on the same port (the proposal's LISTEN extension): a client
  sends ``{"COMMAND": "LISTEN", "DATA": "/path"}`` (or ``IGNORE``) and gets each message at
  that method as a binary OSC bundle with its time tag; a client that stops reading misses the
  frames (each supersedes the last) but not the events, and is cut off, with a log line, far
  behind (``loopback_http.send_bounded``);
- **advertises** itself as ``_oscjson._tcp.local.`` with ``zeroconf``, on the interface it
  binds (loopback by default).

Like ``breather view`` it answers only requests for its own loopback address and only those
that name no Origin or its own (``loopback_http.origin_allowed``), with no CORS header: a web
page open in the user's browser can neither read the tree nor LISTEN.

It exits on SIGINT or SIGTERM (within ``CLOSE_TIMEOUT`` and the zeroconf goodbye), or when the
process that started it is gone (``--parent-pid``, or its own parent).
Nothing that arrives is run: datagrams are read by python-osc and type-checked against the
tree, WebSocket commands are JSON of two known keys, paths are looked up, never evaluated.
"""

from __future__ import annotations

import asyncio
import contextlib
import http
import json
import logging
import math
import os
import socket
import urllib.parse
from collections.abc import Callable
from typing import Any

import psutil
from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message import OscMessage
from websockets.asyncio.server import ServerConnection, serve
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response
from zeroconf import InterfaceChoice, IPVersion, ServiceInfo
from zeroconf.asyncio import AsyncZeroconf

from breather.clients.loopback_http import (
    CLOSE_TIMEOUT,
    abort_behind,
    host_allowed,
    is_loopback,
    origin_allowed,
    response,
    run_until_signalled,
    send_bounded,
)
from breather.clients.mirror import Complaints, Problem, listen_socket, timed_messages
from breather.clients.oscquery_tree import Description, Node, build_tree, event_paths, find, with_values

log = logging.getLogger("breather.oscquery")

SERVICE_TYPE = "_oscjson._tcp.local."
# The attributes a node may have (the proposal's core and optional ones that this serves).
ATTRIBUTES = ("FULL_PATH", "CONTENTS", "TYPE", "ACCESS", "VALUE", "RANGE", "UNIT", "DESCRIPTION")
EXTENSIONS = {"ACCESS": True, "VALUE": True, "RANGE": True, "DESCRIPTION": True, "UNIT": True, "LISTEN": True,
              "TAGS": False, "EXTENDED_TYPE": False, "CLIPMODE": False, "CRITICAL": False, "PATH_CHANGED": False}
OSC_TYPES = {"f": float, "i": int, "s": str}
MAX_INCOMING = 4096  # bytes of a WebSocket command (a LISTEN names one path)
PARENT_CHECK = 0.5  # seconds between looks at the parent process
JSON_TYPE = "application/json"


def _type_tags(params: list[Any]) -> str | None:
    """The type tags of a message's arguments as python-osc read them, or None for other kinds."""
    tags = []
    for value in params:
        if isinstance(value, bool):
            return None
        if isinstance(value, float):
            if not math.isfinite(value):
                return None
            tags.append("f")
        elif isinstance(value, int):
            tags.append("i")
        elif isinstance(value, str):
            tags.append("s")
        else:
            return None
    return "".join(tags)


class _OscProtocol(asyncio.DatagramProtocol):
    def __init__(self, take: Callable[[bytes, tuple[str, int]], None]):
        self.take = take

    def datagram_received(self, data: bytes, addr: tuple[str | Any, int]) -> None:
        self.take(data, (str(addr[0]), int(addr[1])))


class OSCQueryServer:
    """The tree of one description, its latest values, and the three sockets that serve it."""

    def __init__(self, description: Description, host: str = "127.0.0.1", port: int = 0, advertise: bool = True):
        self.description = description
        self.host, self.port, self.advertise = host, port, advertise
        self.starter = os.getppid()  # now, not once serving: it may be gone by then (_watch_parent)
        self.tree = build_tree(description)
        self.methods: dict[str, Node] = {}
        self._collect(self.tree)
        self.latest: dict[str, tuple[float | None, list[Any]]] = {}
        self.listeners: dict[str, set[ServerConnection]] = {path: set() for path in self.methods}
        self.events = event_paths(description)  # the methods a LISTEN client is sent every message of
        self.sockets: set[ServerConnection] = set()
        self.complaints = Complaints(log)
        self.received = 0
        self.skipped = 0  # messages not streamed to a LISTEN client that was behind (or cut off)
        self.service_name = ""

    def _collect(self, node: Node) -> None:
        if "TYPE" in node or "CONTENTS" not in node:
            self.methods[node["FULL_PATH"]] = node
        for child in node.get("CONTENTS", {}).values():
            self._collect(child)

    # The mirror's side.
    def take(self, data: bytes, sender: tuple[str, int]) -> None:
        if sender != ("127.0.0.1", self.description.osc_port):
            self.complaints(Problem("not-the-character", "a datagram from another process than the character's "
                                    "sclang"), sender)
            return
        messages = timed_messages(data)
        if not messages:
            self.complaints(Problem("not-osc", f"a datagram of {len(data)} bytes that is not OSC"), sender)
        for tag, message in messages:
            self.keep(tag, message, sender)

    def keep(self, tag: float | None, message: OscMessage, sender: tuple[str, int]) -> None:
        node = self.methods.get(message.address)
        if node is None:
            self.complaints(Problem("unknown-address", f"no such method in the tree: {message.address[:80]!r}"),
                            sender)
            return
        params = list(message.params)
        if _type_tags(params) != node.get("TYPE", ""):
            self.complaints(Problem("bad-arguments", f"{message.address} takes {node.get('TYPE', 'nothing')!r}"),
                            sender)
            return
        self.received += 1
        if params:
            self.latest[message.address] = (tag, params)
        listening = self.listeners[message.address]
        if listening:
            # python-osc takes a float of Unix seconds for a tag, though it is annotated int.
            builder = OscBundleBuilder(IMMEDIATELY if tag is None else tag)  # type: ignore[arg-type]
            builder.add_content(message)
            self.skipped += send_bounded(listening, builder.build().dgram, message.address not in self.events, log)

    # The HTTP side.
    def host_info(self) -> dict[str, Any]:
        info: dict[str, Any] = {"NAME": f"Breather {self.description.name}", "EXTENSIONS": EXTENSIONS,
                                "OSC_PORT": self.description.osc_port, "OSC_TRANSPORT": "UDP"}
        if is_loopback(self.host):
            info["OSC_IP"] = "127.0.0.1"  # the character's sclang runs beside this process
        elif self.host not in ("0.0.0.0", ""):
            info["OSC_IP"] = self.host
        return info

    def answer(self, target: str) -> tuple[http.HTTPStatus, Any]:
        """The status and JSON (or message) of a GET of `target` (a path and an optional query)."""
        raw_path, _, query = target.partition("?")
        path = urllib.parse.unquote(raw_path)
        if query == "HOST_INFO":
            return http.HTTPStatus.OK, self.host_info()
        attribute = urllib.parse.unquote(query)
        if query and attribute not in ATTRIBUTES:
            return http.HTTPStatus.BAD_REQUEST, (f"unknown attribute {attribute[:60]!r}; ask for one of "
                                                 f"{', '.join(ATTRIBUTES)} or HOST_INFO")
        node = find(self.tree, path)
        if node is None:
            return http.HTTPStatus.NOT_FOUND, f"no OSC address {path[:120]!r} here; GET / for the tree"
        full = with_values(node, {path: params for path, (_, params) in self.latest.items()})
        if not query:
            return http.HTTPStatus.OK, full
        if attribute not in full:
            return http.HTTPStatus.NO_CONTENT, ""
        return http.HTTPStatus.OK, {attribute: full[attribute]}

    def process_request(self, connection: ServerConnection, request: Request) -> Response | None:
        host = request.headers.get("Host")
        if not host_allowed(self.host, self.port, host):
            log.warning("refused a request naming the host %r", (host or "")[:80])
            return response(http.HTTPStatus.FORBIDDEN, b"Forbidden: this server answers only requests for "
                            b"its own loopback address\n")
        origin = request.headers.get("Origin")
        if not origin_allowed(host, origin):
            log.warning("refused a request from the origin %r", (origin or "")[:80])
            return response(http.HTTPStatus.FORBIDDEN, b"Forbidden: this server answers no web page\n")
        if request.headers.get("Upgrade", "").lower() == "websocket":
            return None  # the WebSocket handshake goes on: LISTEN
        status, body = self.answer(request.path)
        if status == http.HTTPStatus.OK:
            return response(status, json.dumps(body, allow_nan=False).encode(), JSON_TYPE)
        if status != http.HTTPStatus.NO_CONTENT:
            log.info("%d for %r", status.value, request.path[:120])
        return response(status, f"{body}\n".encode() if body else b"")

    # The WebSocket side (LISTEN, IGNORE).
    async def socket(self, connection: ServerConnection) -> None:
        listening: set[str] = set()
        self.sockets.add(connection)
        try:
            async for message in connection:
                self.command(connection, message, listening)
        except ConnectionClosed:
            pass
        finally:
            self.sockets.discard(connection)
            for path in listening:
                self.listeners[path].discard(connection)

    def command(self, connection: ServerConnection, message: str | bytes, listening: set[str]) -> None:
        try:
            asked = json.loads(message) if isinstance(message, str) else None
        except json.JSONDecodeError:
            asked = None
        kind = asked.get("COMMAND") if isinstance(asked, dict) else None
        path = asked.get("DATA") if isinstance(asked, dict) else None
        if kind not in ("LISTEN", "IGNORE") or not isinstance(path, str):
            self.complaints(Problem("bad-command", 'a WebSocket message other than {"COMMAND": "LISTEN" or '
                                    '"IGNORE", "DATA": a path}'))
            return
        if path not in self.methods:
            self.complaints(Problem("bad-command", f"{kind} of {path[:80]!r}, which is no method of the tree"))
            return
        if kind == "LISTEN":
            self.listeners[path].add(connection)
            listening.add(path)
        else:
            self.listeners[path].discard(connection)
            listening.discard(path)

    # Advertising.
    def service_info(self) -> ServiceInfo:
        wildcard = self.host in ("0.0.0.0", "")
        addresses = [socket.inet_aton(a) for a in _all_ipv4()] if wildcard else [socket.inet_aton(self.host)]
        name = f"Breather {self.description.name}"
        return ServiceInfo(SERVICE_TYPE, f"{name}.{SERVICE_TYPE}", addresses=addresses, port=self.port,
                           properties={"txtvers": "1"}, server=f"{socket.gethostname()}.local.")

    async def run(self, stop: asyncio.Event, started: Callable[[OSCQueryServer], None] | None = None,
                  parent_pid: int | None = None) -> None:
        """Serve until `stop` is set (or the parent is gone). Raises OSError when a port cannot be had."""
        loop = asyncio.get_running_loop()
        sock = listen_socket(self.host, self.port)
        self.port = sock.getsockname()[1]
        transport, _ = await loop.create_datagram_endpoint(lambda: _OscProtocol(self.take), sock=sock)
        zeroconf: AsyncZeroconf | None = None
        try:
            async with serve(self.socket, self.host, self.port, process_request=self.process_request,
                             max_size=MAX_INCOMING, ping_interval=20, close_timeout=CLOSE_TIMEOUT, logger=log):
                if self.advertise:
                    interfaces = InterfaceChoice.All if self.host in ("0.0.0.0", "") else [self.host]
                    zeroconf = AsyncZeroconf(interfaces=interfaces, ip_version=IPVersion.V4Only)
                    info = self.service_info()
                    await zeroconf.async_register_service(info, allow_name_change=True)
                    self.service_name = info.name
                if started is not None:
                    started(self)
                watcher = (asyncio.create_task(_watch_parent(parent_pid, self.starter, stop)) if parent_pid is not None
                           else None)
                await stop.wait()
                if watcher is not None:
                    watcher.cancel()
                abort_behind(self.sockets)
        finally:
            if zeroconf is not None:
                with contextlib.suppress(Exception):
                    await zeroconf.async_unregister_all_services()
                await zeroconf.async_close()
            transport.close()

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}/"


def _all_ipv4() -> list[str]:
    from zeroconf import get_all_addresses
    return [a for a in get_all_addresses() if not a.startswith("127.")] or ["127.0.0.1"]


async def _watch_parent(pid: int, starter: int, stop: asyncio.Event) -> None:
    """Stop when `pid` (sclang) is gone, or `starter`, the process that started this one: sclang
    starts it through a shell that reports how it ended (BreatherOSCQuery), and a shell killed
    leaves it to init, still serving on the port a restart needs."""
    while not stop.is_set():
        await asyncio.sleep(PARENT_CHECK)
        gone = pid if not psutil.pid_exists(pid) else starter if os.getppid() != starter else None
        if gone is not None:
            log.warning("parent process %d is gone: stopping", gone)
            stop.set()


def serve_oscquery(description: Description, host: str, port: int, advertise: bool = True,
                   parent_pid: int | None = None, started: Callable[[OSCQueryServer], None] | None = None) -> None:
    """Serve until SIGINT, SIGTERM or the parent's end. Raises OSError when the port cannot be had."""
    server = OSCQueryServer(description, host, port, advertise)
    run_until_signalled(lambda stop: server.run(stop, started, parent_pid))

__all__ = ["ATTRIBUTES", "EXTENSIONS", "SERVICE_TYPE", "OSCQueryServer", "serve_oscquery"]
