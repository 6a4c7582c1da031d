"""``breather record``: every frame and event a mirror sends, one JSON object a line.

The take (``take.jsonl``) starts with a header line, then one line per message, in the
order they arrived::

    {"kind": "header", "format": "breather-take", "version": 1, "started": 1767000000.0, "listen": "127.0.0.1:9000"}
    {"kind": "frame", "name": "ada", "tag": 1767000000.25, "arrived": 1767000000.05, "counter": 1, "time": 0.0,
     "lung": 0.01, "thorax": 0.02, "abdomen": 0.01, "neck": 0.1, "nostril": 0.0, "mouth": 0.0, "state": "idle"}
    {"kind": "state", "name": "ada", "tag": ..., "arrived": ..., "state": "inspiration", "time": 2.0}
    {"kind": "group", "name": "ada", "tag": ..., "arrived": ..., "textId": "t1", "start": 0, "end": 31,
     "spoken": "Hello there.", "time": 2.4, "duration": 1.2, "syllables": 3}
    {"kind": "status", ...}, {"kind": "character", "name": "ada", ..., "rate": 60.0, "busIndex": 4, "values": [...]}

``tag`` is the message's time tag in seconds since the Unix epoch (null for a plain message:
"now"), ``arrived`` when it came, on this machine's clock; the other fields are the mirror's
(``breather.clients.mirror``), a frame's state as its label. A ``character`` line is the handshake
reply the recorder asks for when a character's first frame comes. Messages it cannot read
are left out, with a log line on stderr. It ends on SIGINT or SIGTERM, or after
``--seconds``, flushing what it has; each line is flushed within FLUSH_EVERY seconds.
"""

from __future__ import annotations

import json
import logging
import signal
import socket
import time
from collections import Counter
from dataclasses import dataclass, field
from types import FrameType
from typing import IO, Any

from breather.clients.mirror import CHARACTER, Complaints, Handshakes, listen_socket, read_datagram

FORMAT = "breather-take"
VERSION = 1
FLUSH_EVERY = 0.5  # seconds
log = logging.getLogger("breather.record")


@dataclass
class Summary:
    kinds: Counter[str] = field(default_factory=Counter)
    names: set[str] = field(default_factory=set)
    ignored: int = 0
    seconds: float = 0.0

    def line(self, out: str) -> str:
        events = sum(n for kind, n in self.kinds.items() if kind not in ("frame", CHARACTER))
        who = ", ".join(sorted(self.names)) or "none"
        return (f"{out}: {self.kinds['frame']} frames, {events} events in {self.seconds:.1f} s "
                f"(characters: {who}; {self.ignored} datagrams or messages ignored)")


def header(listen: str, started: float) -> dict[str, Any]:
    return {"kind": "header", "format": FORMAT, "version": VERSION, "started": started, "listen": listen}


class Recorder:
    """Writes what arrives at `sock` to `out` until `stop()` or `seconds` have passed."""

    def __init__(self, sock: socket.socket, out: IO[str], seconds: float | None = None):
        self.sock = sock
        self.out = out
        self.seconds = seconds
        self.stopping = False
        self.summary = Summary()
        self.complaints = Complaints(log)
        self.handshakes = Handshakes()

    def stop(self, *_: Any) -> None:
        self.stopping = True

    def write(self, record: dict[str, Any]) -> None:
        self.out.write(json.dumps(record, ensure_ascii=False, allow_nan=False) + "\n")

    def run(self) -> Summary:
        host, port = self.sock.getsockname()[:2]
        started = time.time()
        begun = time.monotonic()
        self.write(header(f"{host}:{port}", started))
        self.out.flush()
        flushed = begun
        self.sock.settimeout(0.1)
        while not self.stopping:
            now = time.monotonic()
            if self.seconds is not None and now - begun >= self.seconds:
                break
            if now - flushed >= FLUSH_EVERY:
                self.out.flush()
                flushed = now
            try:
                data, sender = self.sock.recvfrom(65536)
            except TimeoutError:
                continue
            except OSError as error:  # e.g. ICMP port unreachable after a handshake: go on
                log.debug("receive: %s", error)
                continue
            self.take(data, sender)
        self.out.flush()
        self.summary.seconds = time.monotonic() - begun
        return self.summary

    def take(self, data: bytes, sender: tuple[str, int]) -> None:
        records, problems = read_datagram(data)
        for problem in problems:
            self.summary.ignored += 1
            self.complaints(problem, sender)
        for record in records:
            self.write(record.as_dict())
            self.summary.kinds[record.kind] += 1
            self.summary.names.add(record.name)
            ask = self.handshakes.request_for(record, sender, self.sock.getsockname()[1])
            if ask is not None:
                try:
                    self.sock.sendto(ask, sender)
                except OSError as error:
                    log.info("cannot ask %s:%d for the handshake: %s", sender[0], sender[1], error)


def record(host: str, port: int, out: IO[str], seconds: float | None = None,
           sock: socket.socket | None = None) -> Summary:
    """Record until SIGINT/SIGTERM or `seconds`; the signals' handlers are put back after."""
    sock = sock or listen_socket(host, port)
    recorder = Recorder(sock, out, seconds)

    def stop(signum: int, frame: FrameType | None) -> None:
        recorder.stop()

    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        return recorder.run()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        sock.close()
