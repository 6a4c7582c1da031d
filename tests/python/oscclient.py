"""A small OSC client for the tests: one UDP socket; messages built and parsed by ``protocol``.

``send`` sends any address with any arguments (their OSC types guessed from the Python
values), for the tests of bad requests; everything else goes through the protocol's
classes, as SuperCollider's side must match them.
"""

from __future__ import annotations

import itertools
import os
import socket
import time
from pathlib import Path
from typing import Any, TypeVar

from pythonosc.osc_message import OscMessage
from pythonosc.osc_message_builder import OscMessageBuilder

from breather.protocol import GroupReply, GroupRequest, Message, Ping, Pong, Request, TextForget, TextLoad

_ids = itertools.count(1)
_files = itertools.count(1)


def message(address: str, *args: Any) -> bytes:
    """A datagram of any address and arguments: int, float, str or bytes (a blob)."""
    builder = OscMessageBuilder(address)
    for value in args:
        if isinstance(value, bytes):
            builder.add_arg(value, "b")
        elif isinstance(value, (bool, int)):
            builder.add_arg(int(value), "i")
        elif isinstance(value, float):
            builder.add_arg(value, "f")
        else:
            builder.add_arg(str(value), "s")
    return builder.build().dgram


M = TypeVar("M", bound=Message)


def expect(kind: type[M], reply: OscMessage | None) -> M:
    """The reply as a message of the kind expected; a clear failure if it is another or none."""
    assert reply is not None, f"no reply, where {kind.ADDRESS} was expected"
    assert reply.address == kind.ADDRESS, (reply.address, reply.params)
    return kind.parse(reply)


def group_reply(reply: OscMessage | None) -> GroupReply:
    return expect(GroupReply, reply)


class OscClient:
    def __init__(self, port: int, host: str = "127.0.0.1"):
        self.target = (host, port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.held_back: list[OscMessage] = []  # replies that came while we waited for another
        self.pong: Pong | None = None

    def close(self) -> None:
        self.sock.close()

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.target)

    def send(self, address: str, *args: Any) -> None:
        self.send_raw(message(address, *args))

    def send_message(self, request: Message) -> None:
        self.send_raw(request.to_message().dgram)

    def receive(self, timeout: float = 5.0) -> OscMessage | None:
        self.sock.settimeout(timeout)
        try:
            data, sender = self.sock.recvfrom(65536)
        except TimeoutError:
            return None
        assert sender == self.target, f"a reply came from {sender}, not the service's port"
        return OscMessage(data)

    def wait_for(self, request_id: int, timeout: float = 10.0) -> OscMessage | None:
        deadline = time.monotonic() + timeout
        for i, m in enumerate(self.held_back):
            if m.params and m.params[0] == request_id:
                return self.held_back.pop(i)
        while (left := deadline - time.monotonic()) > 0:
            received = self.receive(left)
            if received is None:
                return None
            if received.params and received.params[0] == request_id:
                return received
            self.held_back.append(received)
        return None

    def request(self, kind: type[Request], *fields: Any, timeout: float = 10.0,
                reply_port: int = 0) -> OscMessage | None:
        """Send a request of the given kind with these fields after id and replyPort; its reply."""
        request = kind(next(_ids), reply_port, *fields)
        self.send_message(request)
        return self.wait_for(request.id, timeout)

    def ping(self, timeout: float = 5.0, tries: int = 1) -> bool:
        for _ in range(tries):
            reply = self.request(Ping, timeout=timeout)
            if reply is not None and reply.address == Pong.ADDRESS:
                self.pong = Pong.parse(reply)
                return True
        return False

    def inbox(self) -> Path:
        """The service's inbox, as its pong names it."""
        if self.pong is None:
            assert self.ping(tries=3), "the service does not answer"
        assert self.pong is not None
        return Path(self.pong.inbox)

    def put_file(self, data: bytes, name: str | None = None) -> str:
        """Write a file into the inbox, whole before it appears under its name; its name."""
        name = name or f"client-{os.getpid()}-{next(_files)}.txt"
        temp = self.inbox() / f".{name}.part"  # a name with a dot the service never takes
        temp.write_bytes(data)
        temp.rename(self.inbox() / name)
        return name

    def load_text(self, text_id: str, data: bytes, timeout: float = 10.0) -> OscMessage | None:
        return self.request(TextLoad, text_id, self.put_file(data), len(data), timeout=timeout)

    def forget(self, text_id: str) -> OscMessage | None:
        return self.request(TextForget, text_id)

    def group(self, text_id: str, offset: int, length_utterance: float = 14.0, urgency_limit: float = 28.0,
              markers: str = "", lang: str = "", rate: float = 175.0, volume: float = 1.0, voice: str = "",
              style: str = "", seed: int = 1, timeout: float = 15.0) -> OscMessage | None:
        return self.request(GroupRequest, text_id, offset, float(length_utterance), float(urgency_limit),
                            markers, lang, float(rate), float(volume), voice, style, seed, timeout=timeout)
