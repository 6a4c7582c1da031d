"""Running sclang from pytest: headless, with the project's class library, time-limited."""

from __future__ import annotations

import select
import socket
import struct
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from pythonosc.osc_message_builder import OscMessageBuilder

from breather.clients.mirror import timed_messages
from breather.offline.takes import free_port, sclang_command, sclang_env

ROOT = Path(__file__).parents[2]


def start_sclang(script: Path, extra_env: dict[str, str]) -> tuple[subprocess.Popen, tempfile.TemporaryDirectory]:
    """Start sclang on a script; the caller waits for it (and kills it on time-out)."""
    tmp = tempfile.TemporaryDirectory()
    proc = subprocess.Popen(sclang_command(script, Path(tmp.name)), env=sclang_env(extra_env),
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return proc, tmp


def run_script(script: Path, extra_env: dict[str, str], timeout: float = 120) -> str:
    """Run sclang on a script that exits by itself; what it printed (up to a kill on time-out)."""
    proc, tmp = start_sclang(script, extra_env)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    finally:
        tmp.cleanup()
    return str(out)


def read_lines(proc: subprocess.Popen) -> tuple[list[str], threading.Thread]:
    """What a started sclang prints, collected line by line as it comes, by a thread."""
    lines: list[str] = []
    stdout = proc.stdout
    assert stdout is not None
    reader = threading.Thread(target=lambda: lines.extend(stdout), daemon=True)
    reader.start()
    return lines, reader


@dataclass
class Received:
    """One message as a client got it: when (Unix time, the kernel's receive time where it can
    say), its bundle's time tag, address, arguments."""

    arrived: float
    tag: float | None
    address: str
    params: list


@dataclass
class MirrorRun:
    received: dict[str, list[Received]]  # by client: its "format[:mapping]"
    handshake: list | None
    output: str  # what sclang printed
    tapped: list[Received] = field(default_factory=list)  # the server's own frame replies (tap=True)

    def of(self, client: str = "breather") -> list[Received]:
        return self.received[client]


def mirror_take(text: str, timeout: float = 150, clients: tuple[str, ...] = ("breather",), tap: bool = False,
                limit: float | None = None, extra_clients: tuple[int, ...] = ()) -> MirrorRun:
    """Run tests/e2e/mirror.scd: a character speaks `text` and mirrors to sockets here.

    One socket a client, each added as "format[:mapping]" (the first gets the handshake); the
    UDP ports `extra_clients` on 127.0.0.1 (a viewer, a recorder) get the breather format too.
    With `tap`, one more socket asks the server itself for its notifications (/notify), and
    gets the mirror synth's frame replies before sclang forwards them. `limit`: how long the
    character may speak, in seconds (default 120).
    """
    sockets = []
    for _ in clients:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", 0))
        sockets.append(sock)
    server_port = free_port()
    env = {"BREATHER_SERVER_PORT": str(server_port), "BREATHER_SIDECAR_PORT": str(free_port()),
           "BREATHER_CLIENTS": " ".join([f"{sock.getsockname()[1]}:{spec}" for sock, spec in zip(sockets, clients,
                                                                                                 strict=True)]
                                        + [f"{port}:breather" for port in extra_clients]),
           "BREATHER_TEXT": text, "BREATHER_MAX_LOGINS": "2" if tap else "1"}
    if limit is not None:
        env["BREATHER_LIMIT"] = str(limit)
    tapper = None
    if tap:
        tapper = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        tapper.bind(("127.0.0.1", 0))
    proc, tmp = start_sclang(ROOT / "tests" / "e2e" / "mirror.scd", env)
    lines: list[str] = []
    stdout = proc.stdout
    assert stdout is not None
    reader = threading.Thread(target=lambda: lines.extend(stdout), daemon=True)
    reader.start()
    run = MirrorRun({spec: [] for spec in clients}, None, "")
    asked = False
    owner = {sock.fileno(): spec for sock, spec in zip(sockets, clients, strict=True)}
    watched = sockets + ([tapper] if tapper else [])
    stamped = {sock.fileno(): _stamp_arrivals(sock) for sock in watched}

    def take(sock: socket.socket) -> None:
        data, arrived = _receive(sock, stamped[sock.fileno()])
        for tag, m in timed_messages(data):
            if sock is tapper:
                if m.address == "/breather/frame":
                    run.tapped.append(Received(arrived, tag, m.address, list(m.params)))
            elif m.address.endswith("/handshake/reply"):
                run.handshake = list(m.params)
            else:
                run.received[owner[sock.fileno()]].append(Received(arrived, tag, m.address, list(m.params)))

    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        announced = [line for line in lines if "E2E LANGPORT" in line]
        if announced and not asked:
            ask = OscMessageBuilder("/breather/e2e/handshake")
            ask.add_arg(sockets[0].getsockname()[1], "i")
            sockets[0].sendto(ask.build().dgram, ("127.0.0.1", int(announced[0].split()[-1])))
            if tapper:
                tapper.sendto(_notify(), ("127.0.0.1", server_port))
            asked = True
        ready, _, _ = select.select(watched, [], [], 0.2)
        for sock in ready:
            take(sock)
    if proc.poll() is None:
        proc.kill()
    proc.wait()
    # sclang has gone: what it sent last is still queued in the sockets, and each client must get all of it.
    for sock in watched:
        while select.select([sock], [], [], 0)[0]:
            take(sock)
    reader.join(5)
    for sock in watched:
        sock.close()
    tmp.cleanup()
    run.output = "".join(lines)
    return run


# The kernel's receive time of each datagram (Linux: SO_TIMESTAMPNS, a struct timespec on the
# system clock), so that arrival times do not wait for this loop; time.time() where it is missing.
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)


def _stamp_arrivals(sock: socket.socket) -> bool:
    try:
        sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
    except OSError:
        return False
    return True


def _receive(sock: socket.socket, stamped: bool) -> tuple[bytes, float]:
    """A datagram and when it arrived (Unix time)."""
    if stamped:
        data, ancillary, _, _ = sock.recvmsg(65536, socket.CMSG_SPACE(16))
        for level, kind, payload in ancillary:
            if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(payload) >= 16:
                seconds, nanoseconds = struct.unpack("qq", payload[:16])
                return data, seconds + nanoseconds * 1e-9
        return data, time.time()
    data, _ = sock.recvfrom(65536)
    return data, time.time()


def run_mirrored(text: str, timeout: float = 150,
                 extra_clients: tuple[int, ...] = ()) -> tuple[list[tuple[float, str, list]], list | None, str]:
    """`mirror_take` with one client here, in the breather format (and `extra_clients`): every
    message it received (arrival time, address, arguments), the handshake reply, and what
    sclang printed."""
    run = mirror_take(text, timeout=timeout, extra_clients=extra_clients)
    return [(r.arrived, r.address, r.params) for r in run.of("breather")], run.handshake, run.output


def _notify() -> bytes:
    """/notify 1: the server sends this socket what it sends its clients, SendReply's replies too."""
    builder = OscMessageBuilder("/notify")
    builder.add_arg(1, "i")
    return builder.build().dgram


# The take the mirror's tests share (conftest's `mirrored`): about forty seconds of speech,
# mirrored in every format at once.
MIRROR_TEXT = ("The lighthouse keeper woke before dawn, as he always did. He climbed the narrow stairs_ "
               "and wiped the lenses. Then he made a pot of coffee and sat by the window. The sea was grey "
               "and quiet, and far out a fishing boat was heading home with its lamps still burning. He wrote "
               "the time in his logbook, and the weather, and the number of gulls on the rail. Nobody had ever "
               "asked him to count the gulls, but he had done it for eleven years, and he was not going to stop "
               "now. When the sun came up he switched off the great lamp and went down to sleep.")
MIRROR_CLIENTS = ("breather", "values", "vmc", "vrchat", "vmc:arkit", "values:arkit")
