"""What the package's small web servers (``breather view``, ``breather oscquery``) share.

Both serve plain HTTP beside a WebSocket from one ``websockets`` server, answering GETs in
its ``process_request`` hook, until SIGINT or SIGTERM (``run_until_signalled``). On
loopback (the default) they answer only requests whose Host header names this server on
loopback, so a web page elsewhere cannot read them through a DNS name rebound to 127.0.0.1;
``response`` builds each answer with headers that keep a browser from sniffing or caching it.
"""

from __future__ import annotations

import asyncio
import email.utils
import http
import ipaddress
import signal
from collections.abc import Awaitable, Callable

from websockets.datastructures import Headers
from websockets.http11 import Response

SECURITY_HEADERS = {
    "Cache-Control": "no-store",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
}
TEXT = "text/plain; charset=utf-8"


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def host_allowed(bind_host: str, bind_port: int, host: str | None) -> bool:
    """Whether a request's Host header may be answered by a server bound to bind_host:bind_port."""
    if not is_loopback(bind_host):
        return True  # the user chose an address others reach: any name for it will do
    if host is None:
        return False
    name, _, port = host.rpartition(":")
    return port == str(bind_port) and is_loopback(name.strip("[]"))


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
