"""WebSocket clients that stop reading, against ``breather view`` and ``breather oscquery``: each
client's backlog stays bounded (frames dropped, events kept, a client far behind cut off), and
SIGTERM ends either tool at once (issue 24, item 1)."""

from __future__ import annotations

import asyncio
import base64
import json
import os
import signal
import socket
import subprocess
import time
from typing import Any

import pytest
from commands import BREATHER
from pythonosc.osc_message_builder import OscMessageBuilder
from test_oscquery_cli import description, frame
from test_oscquery_e2e import free_tcp_and_udp_port
from viewing import Tool, group
from viewing import frame as viewer_frame

from breather.clients import loopback_http
from breather.clients.oscquery import OSCQueryServer
from breather.clients.oscquery_tree import Description
from breather.clients.viewer import SOCKET_PATH, Viewer
from breather.protocol import mirror_address

SMALL_RECEIVE_BUFFER = 4096  # bytes: the stalled client's socket takes almost nothing
FLOOD_BYTES = 3 * 1024 * 1024  # what is sent at a stalled client: far past any bound
# A bound with room for the messages written once the backlog has just passed it.
SLACK = 64 * 1024
EXIT_WITHIN = loopback_http.CLOSE_TIMEOUT + 1.5  # seconds from SIGTERM to the tool's exit


def handshake(port: int, path: str) -> bytes:
    key = base64.b64encode(os.urandom(16)).decode()
    return (f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
            f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode()


def stalled_socket(port: int) -> socket.socket:
    sock = socket.socket()
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, SMALL_RECEIVE_BUFFER)
    return sock


async def stalled_client(port: int, path: str, first: bytes = b"") -> socket.socket:
    """A WebSocket client that completes the handshake, sends `first` (a frame) and never reads again."""
    loop = asyncio.get_running_loop()
    sock = stalled_socket(port)
    sock.setblocking(False)
    await loop.sock_connect(sock, ("127.0.0.1", port))
    await loop.sock_sendall(sock, handshake(port, path))
    head = await loop.sock_recv(sock, 256)
    assert head.startswith(b"HTTP/1.1 101"), head
    if first:
        await loop.sock_sendall(sock, first)
    return sock


def masked_text(text: str) -> bytes:
    """A client's WebSocket text frame (masked, as the protocol requires), of under 126 bytes."""
    data = text.encode()
    mask = os.urandom(4)
    return bytes([0x81, 0x80 | len(data)]) + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data))


async def until(predicate: Any, seconds: float = 5.0) -> None:
    deadline = time.monotonic() + seconds
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        await asyncio.sleep(0.01)


def backlogs(connections: Any) -> list[int]:
    return [loopback_http.backlog(connection) for connection in connections]


# --- breather view ----------------------------------------------------------------------

async def flood_viewer(events_only: bool = False) -> tuple[Viewer, list[int], list[int], int]:
    """A viewer with one stalled page, fed FLOOD_BYTES of frames (or of events) then ten events; the
    page's backlog after the flood and after the ten events, and the bytes of one event."""
    viewer = Viewer(osc_port=0, http_port=0)
    stop = asyncio.Event()
    ready = asyncio.Event()
    task = asyncio.create_task(viewer.run(stop, lambda _: ready.set()))
    await ready.wait()
    sender = ("127.0.0.1", 9)  # the datagrams are handed over here, none lost; the asks go nowhere
    sock = await stalled_client(viewer.http_port, SOCKET_PATH)
    try:
        await until(lambda: len(viewer.clients) == 1)
        event = group("ada", "the words said")
        one = event if events_only else viewer_frame("ada", 1, 0.5)
        for counter in range(1, FLOOD_BYTES // len(one)):
            viewer.take(one, sender)
            if counter % 500 == 0:
                await asyncio.sleep(0)  # the loop writes what the socket takes
        after_flood = backlogs(viewer.clients)
        for _ in range(10):
            viewer.take(event, sender)
        after_events = backlogs(viewer.clients)
        return viewer, after_flood, after_events, len(viewer.latest["ada"]["group"])
    finally:
        stop.set()
        await asyncio.wait_for(task, EXIT_WITHIN)
        sock.close()


def assert_frames_dropped_events_kept(server: Any, after_frames: list[int], after_events: list[int],
                                     event_bytes: int) -> None:
    """One stalled client: its frames stopped at the bound, each of the 10 events still queued."""
    assert len(after_frames) == 1
    assert after_frames[0] < loopback_http.SUPERSEDED_BACKLOG + SLACK, "frames were queued without bound"
    assert server.skipped > 0
    assert after_events[0] >= after_frames[0] + 10 * event_bytes, "every event is still queued"


def test_a_page_that_stops_reading_misses_frames_not_events():
    assert_frames_dropped_events_kept(*asyncio.run(flood_viewer()))


def test_a_page_far_behind_is_cut_off_with_a_log_line(caplog):
    viewer, after_flood, _, _ = asyncio.run(flood_viewer(events_only=True))
    assert after_flood == [] or after_flood[0] < loopback_http.MAX_BACKLOG + SLACK, "events were queued without bound"
    assert viewer.skipped > 0
    assert "fell" in caplog.text and "bytes behind" in caplog.text


def flood_over_udp(tool_port: int, datagrams: list[bytes], sock: socket.socket) -> None:
    for i, dgram in enumerate(datagrams):
        sock.sendto(dgram, ("127.0.0.1", tool_port))
        if i % 200 == 0:
            time.sleep(0.001)  # the tool's UDP buffer is not overrun


def exit_time(proc: subprocess.Popen[Any]) -> float:
    started = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return float("inf")
    return time.monotonic() - started


@pytest.mark.slow  # a process started and stopped: seconds
def test_sigterm_ends_the_viewer_at_once_with_a_page_that_stopped_reading():
    viewer = Tool("view", "--osc-port", "0", "--http-port", "0")
    port = int(viewer.url.rstrip("/").rpartition(":")[2])
    with stalled_socket(port) as sock:
        sock.connect(("127.0.0.1", port))
        sock.sendall(handshake(port, SOCKET_PATH))
        assert sock.recv(256).startswith(b"HTTP/1.1 101")
        one = viewer_frame("ada", 1, 0.5)
        flood_over_udp(viewer.osc_port, [one] * (4 * 1024 * 1024 // len(one)),
                       viewer.sock)
        time.sleep(0.3)
        seconds = exit_time(viewer.proc)
    code, _, log = viewer.stop()
    assert seconds < EXIT_WITHIN, f"SIGTERM took {seconds:.1f} s: {log[-2000:]}"
    assert code == 0


# --- breather oscquery ------------------------------------------------------------------

def listen(path: str) -> bytes:
    return masked_text(json.dumps({"COMMAND": "LISTEN", "DATA": path}))


def event_message(text: str) -> Any:
    message = OscMessageBuilder(mirror_address("ada", "status"))
    message.add_arg(text, "s")
    message.add_arg(1.5, "f")
    return message.build()


async def flood_oscquery() -> tuple[OSCQueryServer, list[int], list[int], int]:
    osc_port = 57120
    server = OSCQueryServer(Description.from_data(description(osc_port)), advertise=False)
    stop = asyncio.Event()
    ready = asyncio.Event()
    task = asyncio.create_task(server.run(stop, lambda _: ready.set()))
    await ready.wait()
    sender = ("127.0.0.1", osc_port)
    lung, status = mirror_address("ada", "lung"), mirror_address("ada", "status")
    sock = await stalled_client(server.port, "/", listen(lung) + listen(status))
    try:
        await until(lambda: server.listeners[lung] and server.listeners[status])
        one = frame(0.5, 1767225600.0)
        for i in range(1, FLOOD_BYTES // len(one)):
            server.take(one, sender)
            if i % 500 == 0:
                await asyncio.sleep(0)
        after_frames = backlogs(server.listeners[lung])
        event = event_message("playing")
        for _ in range(10):
            server.keep(None, event, sender)
        after_events = backlogs(server.listeners[status])
        return server, after_frames, after_events, len(event.dgram)
    finally:
        stop.set()
        await asyncio.wait_for(task, EXIT_WITHIN)
        sock.close()


def test_a_listen_client_that_stops_reading_misses_frames_not_events():
    assert_frames_dropped_events_kept(*asyncio.run(flood_oscquery()))


@pytest.mark.slow  # a process started and stopped: seconds
def test_sigterm_ends_oscquery_at_once_with_a_listen_client_that_stopped_reading(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as character:
        character.bind(("127.0.0.1", 0))
        path = tmp_path / "ada.json"
        path.write_text(json.dumps(description(character.getsockname()[1])))
        port = free_tcp_and_udp_port()
        proc = subprocess.Popen([BREATHER, "oscquery", "--description", str(path), "--port", str(port),
                                 "--no-zeroconf"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        try:
            assert proc.stdout is not None and "at http://" in proc.stdout.readline()
            with stalled_socket(port) as sock:
                sock.connect(("127.0.0.1", port))
                sock.sendall(handshake(port, "/"))
                assert sock.recv(256).startswith(b"HTTP/1.1 101")
                sock.sendall(listen(mirror_address("ada", "lung")))
                time.sleep(0.2)  # the command is read before the frames come
                one = frame(0.5, 1767225600.0)
                flood_over_udp(port, [one] * (4 * 1024 * 1024 // len(one)),
                               character)
                time.sleep(0.3)
                seconds = exit_time(proc)
        finally:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
    assert seconds < EXIT_WITHIN, f"SIGTERM took {seconds:.1f} s"
    assert proc.returncode == 0
