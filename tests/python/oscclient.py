"""A small OSC client for the tests: one UDP socket, python-osc to build and parse."""

from __future__ import annotations

import itertools
import socket
import time

from pythonosc.osc_message import OscMessage
from pythonosc.osc_message_builder import OscMessageBuilder

_ids = itertools.count(1)


def message(address: str, *args) -> bytes:
    builder = OscMessageBuilder(address)
    for value in args:
        if isinstance(value, bytes):
            builder.add_arg(value, "b")
        elif isinstance(value, bool) or isinstance(value, int):
            builder.add_arg(int(value), "i")
        elif isinstance(value, float):
            builder.add_arg(value, "f")
        else:
            builder.add_arg(str(value), "s")
    return builder.build().dgram


class OscClient:
    def __init__(self, port: int, host: str = "127.0.0.1"):
        self.target = (host, port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.inbox: list[OscMessage] = []

    def close(self) -> None:
        self.sock.close()

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.target)

    def send(self, address: str, *args) -> None:
        self.send_raw(message(address, *args))

    def receive(self, timeout: float = 5.0) -> OscMessage | None:
        self.sock.settimeout(timeout)
        try:
            data, sender = self.sock.recvfrom(65536)
        except socket.timeout:
            return None
        assert sender == self.target, f"a reply came from {sender}, not the service's port"
        return OscMessage(data)

    def wait_for(self, request_id: int, timeout: float = 10.0) -> OscMessage | None:
        deadline = time.monotonic() + timeout
        for i, m in enumerate(self.inbox):
            if m.params and m.params[0] == request_id:
                return self.inbox.pop(i)
        while (left := deadline - time.monotonic()) > 0:
            m = self.receive(left)
            if m is None:
                return None
            if m.params and m.params[0] == request_id:
                return m
            self.inbox.append(m)
        return None

    def request(self, address: str, *args, timeout: float = 10.0, reply_port: int = 0) -> OscMessage | None:
        request_id = next(_ids)
        self.send(address, request_id, reply_port, *args)
        return self.wait_for(request_id, timeout)

    def ping(self, timeout: float = 5.0, tries: int = 1) -> bool:
        for _ in range(tries):
            reply = self.request("/breather/ping", timeout=timeout)
            if reply is not None and reply.address == "/breather/pong":
                return True
        return False

    def send_text(self, text_id: str, data: bytes, piece: int = 8192) -> OscMessage | None:
        from breather.texts import checksum

        for offset in range(0, len(data), piece):
            self.send("/breather/text/piece", 0, 0, text_id, offset, data[offset:offset + piece])
        return self.request("/breather/text/end", text_id, len(data), checksum(data))

    def group(self, text_id: str, offset: int, length_utterance: float = 14.0, urgency_limit: float = 28.0,
              markers: str = "", lang: str = "", rate: float = 175.0, volume: float = 1.0, voice: str = "",
              timeout: float = 15.0) -> OscMessage | None:
        return self.request("/breather/group", text_id, offset, float(length_utterance), float(urgency_limit),
                            markers, lang, float(rate), float(volume), voice, timeout=timeout)


GROUP_FIELDS = ("id", "textId", "status", "start", "end", "syllables", "break", "spoken", "path",
                "duration", "speechStart", "speechEnd", "message")


def group_fields(reply: OscMessage) -> dict:
    assert reply.address == "/breather/group/reply", (reply.address, reply.params)
    return dict(zip(GROUP_FIELDS, reply.params))
