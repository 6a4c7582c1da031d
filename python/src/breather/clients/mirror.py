"""Reading what a Breather mirror sends: frames and events, each with its time tag.

The tools that listen to a mirror (``breather view``, ``breather record``) hand every UDP
datagram to ``read_datagram``, which gives the messages it understood as ``Received``
records and says in words what it did not. A datagram may be a plain message or a bundle,
nested or not: a message in a bundle carries the bundle's time tag (seconds since the Unix
epoch, the moment the server acts or the values are heard); a plain message, or a bundle
tagged "immediately", has no tag (``tag`` is None) and means "now", its arrival.
The real tag is kept even when it has passed (python-osc's ``OscPacket`` would replace a
past tag with the arrival time): a recording shows how late a message came.

Nothing that arrives is run or interpreted beyond these checks: the address must be
``/breather/<name>/<kind>`` with a known kind (``protocol.MIRROR_FRAME``, ``MIRROR_EVENTS``,
the handshake reply), the name 1 to 64 letters, digits or ``_ . : + -``, the arguments of
the right count (more are ignored, for later versions) and types, numbers finite, strings
at most MAX_STRING characters. Anything else is a problem, to log and drop; the listener
goes on. ``Complaints`` logs problems without flooding the log.
"""

from __future__ import annotations

import logging
import math
import re
import socket
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_message import OscMessage
from pythonosc.osc_message_builder import OscMessageBuilder
from pythonosc.parsing import osc_types

from breather.protocol import (
    MIRROR_EVENTS,
    MIRROR_FRAME,
    MIRROR_HANDSHAKE,
    MIRROR_HANDSHAKE_REPLY,
    MIRROR_PREFIX,
    MIRROR_VALUES,
    mirror_address,
    state_label,
)

NAME = re.compile(r"[\w.:+-]{1,64}")
MAX_STRING = 8192  # characters of any string argument (a breath group's text is far shorter)
FRAME_KINDS = ("frame",)
EVENT_KINDS = tuple(MIRROR_EVENTS)
CHARACTER = "character"  # the kind of a handshake reply's record
RECEIVE_BUFFER = 1 << 20  # bytes of a listening socket's buffer: room for a burst; the system may give less


@dataclass(frozen=True)
class Received:
    """One message of a mirror: its kind (frame, state, group, status or character), the
    character's name, its time tag (None: none, "now") and arrival (both Unix seconds), and
    its fields by their wire names (a frame's state as its label: idle, inspiration...)."""

    kind: str
    name: str
    tag: float | None
    arrived: float
    fields: dict[str, Any] = field(default_factory=dict)

    @property
    def when(self) -> float:
        """When it takes effect: its tag, or its arrival when it has none."""
        return self.arrived if self.tag is None else self.tag

    def as_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "name": self.name, "tag": self.tag, "arrived": self.arrived, **self.fields}


class Problem(Exception):
    """What was wrong with a datagram or a message: `key` names the kind of fault (for
    ``Complaints``), the message says what it was."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


def shown(text: str, limit: int = 60) -> str:
    """A piece of untrusted text for a log line: quoted, escaped, cut short."""
    return repr(text[:limit]) + ("..." if len(text) > limit else "")


def _messages(data: bytes) -> list[tuple[float | None, OscMessage]]:
    """The messages of a datagram, each with its time tag."""
    if OscBundle.dgram_is_bundle(data):
        return list(_walk(OscBundle(data)))
    if OscMessage.dgram_is_message(data):
        return [(None, OscMessage(data))]
    raise Problem("not-osc", f"a datagram of {len(data)} bytes that is not OSC")


def _walk(bundle: OscBundle) -> Iterator[tuple[float | None, OscMessage]]:
    tag = None if bundle.timestamp == osc_types.IMMEDIATELY else float(bundle.timestamp)
    for content in bundle:
        if isinstance(content, OscBundle):
            yield from _walk(content)
        else:
            yield tag, content


def _value(value: Any, name: str, osc_type: str) -> Any:
    if osc_type == "s":
        if not isinstance(value, str):
            raise Problem("bad-arguments", f"{name} must be a string, not {type(value).__name__}")
        if len(value) > MAX_STRING:
            raise Problem("bad-arguments", f"{name} is {len(value)} characters, more than {MAX_STRING}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise Problem("bad-arguments", f"{name} must be a finite number, not {shown(repr(value), 30)}")
    if osc_type == "i":
        if value != int(value):
            raise Problem("bad-arguments", f"{name} must be a whole number, not {value}")
        return int(value)
    return float(value)


def _fields(args: list[Any], spec: tuple[tuple[str, str], ...], address: str) -> dict[str, Any]:
    if len(args) < len(spec):
        raise Problem("bad-arguments", f"{shown(address)} takes {len(spec)} arguments, not {len(args)}")
    return {name: _value(value, name, osc_type) for value, (name, osc_type) in zip(args, spec, strict=False)}


def _handshake_reply(args: list[Any], address: str) -> dict[str, Any]:
    head = _fields(args, (("name", "s"), ("rate", "f"), ("busIndex", "i"), ("count", "i")), address)
    count = head["count"]
    if not 0 <= count <= 64 or len(args) < 4 + count:
        raise Problem("bad-arguments", f"{shown(address)} names {count} values but carries {len(args) - 4}")
    names = [_value(v, "a value name", "s") for v in args[4:4 + count]]
    return {"rate": head["rate"], "busIndex": head["busIndex"], "values": names}


def parse_message(message: OscMessage, tag: float | None, arrived: float) -> Received:
    """The record of one message, or Problem."""
    address = message.address
    prefix = MIRROR_PREFIX + "/"
    if not address.startswith(prefix):
        raise Problem("unknown-address", f"no such address: {shown(address)}")
    name, _, kind = address[len(prefix):].partition("/")
    if kind not in (*FRAME_KINDS, *EVENT_KINDS, MIRROR_HANDSHAKE_REPLY):
        raise Problem("unknown-address", f"no such address: {shown(address)}")
    if not NAME.fullmatch(name):
        raise Problem("bad-name", f"a character's name must be 1 to 64 letters, digits or _ . : + -, "
                                  f"not {shown(name)}")
    args = list(message.params)
    if kind == "frame":
        fields = _fields(args, MIRROR_FRAME, address)
        fields["state"] = state_label(fields["state"])
        return Received("frame", name, tag, arrived, fields)
    if kind == MIRROR_HANDSHAKE_REPLY:
        return Received(CHARACTER, name, tag, arrived, _handshake_reply(args, address))
    return Received(kind, name, tag, arrived, _fields(args, MIRROR_EVENTS[kind], address))


def timed_messages(data: bytes) -> list[tuple[float | None, OscMessage]]:
    """Every message of a datagram, whatever its address, with its time tag (None: none, "now");
    [] when it is not OSC. For receivers of the mirror's other formats (values, VMC, VRChat)."""
    try:
        return _messages(data)
    except Exception:  # noqa: BLE001 - what is not OSC is dropped
        return []


def read_datagram(data: bytes, arrived: float | None = None) -> tuple[list[Received], list[Problem]]:
    """The mirror messages of one datagram and the problems of the rest; never raises."""
    arrived = time.time() if arrived is None else arrived
    try:
        messages = _messages(data)
    except Problem as problem:
        return [], [problem]
    except Exception as error:  # noqa: BLE001 - whatever python-osc makes of bad bytes, it is dropped
        return [], [Problem("not-osc", f"a datagram of {len(data)} bytes that is not OSC ({type(error).__name__})")]
    records, problems = [], []
    for tag, message in messages:
        try:
            records.append(parse_message(message, tag, arrived))
        except Problem as problem:
            problems.append(problem)
        except Exception as error:  # noqa: BLE001 - a message python-osc could not read: dropped
            problems.append(Problem("not-osc", f"an unreadable message ({type(error).__name__})"))
    return records, problems


def handshake_request(name: str, reply_port: int) -> bytes:
    """``/breather/<name>/handshake replyPort``: ask a character's sclang for its schema."""
    builder = OscMessageBuilder(mirror_address(name, MIRROR_HANDSHAKE))
    builder.add_arg(reply_port, "i")
    return builder.build().dgram


class Handshakes:
    """Asks each character once for its schema (frame rate, value names), the first time
    one of its frames comes from sclang on this machine (the mirror answers only there)."""

    MAX = 64

    def __init__(self) -> None:
        self.asked: set[tuple[str, tuple[str, int]]] = set()

    def request_for(self, record: Received, sender: tuple[str, int], reply_port: int) -> bytes | None:
        key = (record.name, (sender[0], sender[1]))
        if record.kind != "frame" or key in self.asked or sender[0] != "127.0.0.1" or len(self.asked) >= self.MAX:
            return None
        self.asked.add(key)
        return handshake_request(record.name, reply_port)


def listen_socket(host: str, port: int) -> socket.socket:
    """A UDP socket bound to `host`:`port` (0: a free one) to receive a mirror on; OSError if it cannot be."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER)
    except OSError:
        pass
    try:
        sock.bind((host, port))
    except OSError:
        sock.close()
        raise
    return sock


class Complaints:
    """Logs problems: the first of each kind at once, then at most one line per kind every
    `interval` seconds, counting those it kept quiet about, so that a flood of bad datagrams
    cannot flood the log."""

    def __init__(self, log: logging.Logger, interval: float = 5.0):
        self.log = log
        self.interval = interval
        self.last: dict[str, float] = {}
        self.quiet: dict[str, int] = {}
        self.count = 0

    def __call__(self, problem: Problem, sender: tuple[str, int] | None = None) -> None:
        self.count += 1
        now = time.monotonic()
        key = problem.key
        if key in self.last and now - self.last[key] < self.interval:
            self.quiet[key] = self.quiet.get(key, 0) + 1
            return
        more = self.quiet.pop(key, 0)
        self.last[key] = now
        origin = f" from {sender[0]}:{sender[1]}" if sender else ""
        extra = f" ({more} more like it ignored since)" if more else ""
        self.log.warning("ignored%s: %s%s", origin, problem, extra)


__all__ = ["MIRROR_VALUES", "Complaints", "Handshakes", "Problem", "Received", "handshake_request", "listen_socket",
           "parse_message", "read_datagram", "timed_messages"]
