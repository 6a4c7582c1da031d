"""What the package's small web servers (``breather view``, ``breather oscquery``) share.

Both serve plain HTTP beside a WebSocket from one ``websockets`` server, answering GETs in
its ``process_request`` hook, until SIGINT or SIGTERM (``run_until_signalled``). On
loopback (the default) they answer only requests whose Host header names this server on
loopback, so a web page elsewhere cannot read them through a DNS name rebound to 127.0.0.1;
they answer a request that names an Origin only when it is their own (``origin_allowed``: a
foreign web page, or a sandboxed one's ``null``, gets 403), and send no CORS header, so a page
open in the user's browser can neither read them nor LISTEN. ``response`` builds each answer
with headers that keep a browser from sniffing or caching it.

**Slow clients.** ``websockets``' ``broadcast`` has no backpressure: what a client does not read
piles up in its transport's buffer. ``send_bounded`` drops what the next message supersedes
(frames) for a client more than SUPERSEDED_BACKLOG bytes behind, keeps the rest (events), and
aborts a client more than MAX_BACKLOG bytes behind, with a log line; ``abort_behind`` ends, at
shutdown, the clients whose closing handshake would wait behind their backlog for ever.
"""

from __future__ import annotations

import asyncio
import email.utils
import http
import logging
import signal
from collections.abc import Awaitable, Callable, Iterable

from websockets.asyncio.server import ServerConnection, broadcast
from websockets.datastructures import Headers
from websockets.http11 import Response

from breather.protocol import is_loopback

__all__ = ["CLOSE_TIMEOUT", "MAX_BACKLOG", "SUPERSEDED_BACKLOG", "TEXT", "abort_behind", "backlog", "host_allowed",
           "is_loopback", "origin_allowed", "response", "run_until_signalled", "send_bounded"]

SECURITY_HEADERS = {
    "Cache-Control": "no-store",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
}
TEXT = "text/plain; charset=utf-8"
# Bytes waiting to be written to one WebSocket client: past the first, the messages a later one
# supersedes (frames) are not queued for it; past the second, it is cut off. A client that
# reads keeps its backlog near zero; 16 characters at 60 frames/s are about 200 kB a second.
SUPERSEDED_BACKLOG = 256 * 1024
MAX_BACKLOG = 4 * 1024 * 1024
# Seconds a client that reads has to complete the closing handshake at shutdown.
CLOSE_TIMEOUT = 1.0


def host_allowed(bind_host: str, bind_port: int, host: str | None) -> bool:
    """Whether a request's Host header may be answered by a server bound to bind_host:bind_port."""
    if not is_loopback(bind_host):
        return True  # the user chose an address others reach: any name for it will do
    if host is None:
        return False
    name, _, port = host.rpartition(":")
    return port == str(bind_port) and is_loopback(name.strip("[]"))


def origin_allowed(host: str | None, origin: str | None) -> bool:
    """Whether a request with this Origin header may be answered: none (a script, not a web page) or
    this server's own origin. A foreign page, or a sandboxed or file one (``null``), may not."""
    return origin is None or (host is not None and origin == f"http://{host}")


def backlog(connection: ServerConnection) -> int:
    """The bytes written to a client that its socket has not taken yet."""
    return connection.transport.get_write_buffer_size()


def send_bounded(clients: Iterable[ServerConnection], message: str | bytes, superseded: bool,
                 log: logging.Logger) -> int:
    """Broadcast `message` to the clients that keep up; return how many were skipped (or cut off).

    `superseded`: a later message replaces this one (a frame), so a client behind may miss it.
    """
    keeping_up = []
    skipped = 0
    for connection in clients:
        if connection.transport.is_closing():
            continue  # cut off already, or closing
        queued = backlog(connection)
        if queued > MAX_BACKLOG:
            log.warning("closed a WebSocket client %s that fell %d bytes behind (it does not read)",
                        _peer(connection), queued)
            connection.transport.abort()
            skipped += 1
        elif superseded and queued > SUPERSEDED_BACKLOG:
            skipped += 1
        else:
            keeping_up.append(connection)
    broadcast(keeping_up, message)
    return skipped


def abort_behind(clients: Iterable[ServerConnection]) -> None:
    """Cut off the clients with a backlog: their closing handshake would wait behind it."""
    for connection in list(clients):
        if backlog(connection):
            connection.transport.abort()


def _peer(connection: ServerConnection) -> str:
    address = connection.transport.get_extra_info("peername")
    return f"{address[0]}:{address[1]}" if isinstance(address, tuple) else "(unknown)"


def response(status: http.HTTPStatus, body: bytes, content_type: str = TEXT,
             extra: dict[str, str] | None = None) -> Response:
    headers = Headers([("Date", email.utils.formatdate(usegmt=True)), ("Connection", "close"),
                       ("Content-Length", str(len(body))), ("Content-Type", content_type),
                       *SECURITY_HEADERS.items(), *(extra or {}).items()])
    return Response(status.value, status.phrase, headers, body)


def run_until_signalled(serve: Callable[[asyncio.Event], Awaitable[None]]) -> None:
    """Run ``serve(stop)`` in a new event loop; SIGINT and SIGTERM set ``stop``."""
    async def main() -> None:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)
        try:
            await serve(stop)
        finally:
            for sig in (signal.SIGINT, signal.SIGTERM):
                loop.remove_signal_handler(sig)
    asyncio.run(main())
