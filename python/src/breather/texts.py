"""Texts the sidecar holds for SuperCollider, sent in pieces, and their breath groups.

A text is far longer than one UDP datagram, so it arrives as pieces of UTF-8 bytes at
byte offsets and is confirmed by its byte length and Adler-32 checksum. Offsets on the
wire are UTF-8 byte offsets, because that is how sclang indexes its Strings; the parser
works in characters, and ``HeldText`` converts between the two.

The store is bounded: it keeps the texts used most recently, up to a count and a total
size. SuperCollider holds the authoritative copy, so a text the store let go is simply sent
again when the sidecar answers "unknown text".
"""

from __future__ import annotations

import bisect
import threading
import zlib
from collections import OrderedDict
from itertools import accumulate

from breather.groups import BreathGroup, TextIndex

MAX_TEXT_BYTES = 16 * 1024 * 1024
MAX_TEXT_ID = 128


class TextError(ValueError):
    """A request about a text that cannot be served; ``code`` names the kind."""

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code = code


def checksum(data: bytes) -> str:
    """Adler-32 of the bytes, as 8 lower-case hex digits (easy to compute in sclang)."""
    return f"{zlib.adler32(data) & 0xFFFFFFFF:08x}"


def check_text_id(text_id: str) -> None:
    if not text_id or len(text_id) > MAX_TEXT_ID or not all(c.isalnum() or c in "-_.:" for c in text_id):
        raise TextError("bad-request", f"text id {text_id[:MAX_TEXT_ID]!r} must be 1 to {MAX_TEXT_ID} "
                        "letters, digits or - _ . :")


class HeldText:
    """One whole text, with its breath-group indexes and byte/character offset maps."""

    def __init__(self, data: bytes):
        self.data = data
        self.text = data.decode("utf-8")
        self._char_to_byte: list[int] | None = None
        self._indexes: dict[tuple[tuple[str, ...], str], TextIndex] = {}
        self._lock = threading.Lock()

    def index(self, markers: tuple[str, ...], lang: str) -> TextIndex:
        with self._lock:
            key = (markers, lang)
            if key not in self._indexes:
                if len(self._indexes) >= 4:
                    self._indexes.pop(next(iter(self._indexes)))
                self._indexes[key] = TextIndex(self.text, markers, lang)
            return self._indexes[key]

    def _offsets(self) -> list[int]:
        with self._lock:
            if self._char_to_byte is None:
                self._char_to_byte = [0, *accumulate(len(c.encode("utf-8")) for c in self.text)]
            return self._char_to_byte

    def byte_offset(self, char_offset: int) -> int:
        if len(self.data) == len(self.text):  # ASCII: the two agree
            return char_offset
        return self._offsets()[char_offset]

    def char_offset(self, byte_offset: int) -> int:
        if len(self.data) == len(self.text):
            return byte_offset
        offsets = self._offsets()
        i = bisect.bisect_left(offsets, byte_offset)
        if i >= len(offsets) or offsets[i] != byte_offset:
            raise TextError("bad-offset", f"byte offset {byte_offset} falls inside a character")
        return i

    def group_at(self, byte_offset: int, length_utterance: float, urgency_limit: float,
                 markers: tuple[str, ...], lang: str) -> tuple[BreathGroup, int, int]:
        """The group starting at a byte offset, with its byte start and end."""
        if not 0 <= byte_offset < len(self.data):
            raise TextError("bad-offset", f"offset {byte_offset} is outside the text ({len(self.data)} bytes)")
        start = self.char_offset(byte_offset)
        try:
            group = self.index(markers, lang).next_group(start, length_utterance, urgency_limit)
        except ValueError as error:
            raise TextError("bad-offset", str(error)) from None
        return group, byte_offset, self.byte_offset(group.end)


class _Pending:
    def __init__(self) -> None:
        self.pieces: dict[int, bytes] = {}


class TextStore:
    def __init__(self, max_texts: int = 256, max_bytes: int = 64 * 1024 * 1024):
        self.max_texts = max_texts
        self.max_bytes = max_bytes
        self._held: OrderedDict[str, HeldText] = OrderedDict()
        self._pending: OrderedDict[str, _Pending] = OrderedDict()
        self._lock = threading.Lock()

    def add_piece(self, text_id: str, offset: int, piece: bytes) -> None:
        check_text_id(text_id)
        if offset < 0 or offset + len(piece) > MAX_TEXT_BYTES:
            raise TextError("bad-request", f"piece at {offset} of {len(piece)} bytes is outside 0..{MAX_TEXT_BYTES}")
        with self._lock:
            pending = self._pending.pop(text_id, None) or _Pending()
            self._pending[text_id] = pending
            pending.pieces[offset] = piece
            while len(self._pending) > 16:  # texts begun and never ended
                self._pending.popitem(last=False)

    def finish(self, text_id: str, length: int, expected: str) -> HeldText:
        """Join the pieces of a text; it must have the length and checksum given."""
        check_text_id(text_id)
        with self._lock:
            pending = self._pending.pop(text_id, None)
        if pending is None:
            if length == 0:
                pending = _Pending()
            else:
                raise TextError("incomplete-text", f"no pieces of text {text_id!r} arrived")
        data = bytearray()
        for offset in sorted(pending.pieces):
            piece = pending.pieces[offset]
            if offset > len(data):
                break  # a gap: a piece was lost
            data[offset:offset + len(piece)] = piece
        data = bytes(data)
        if len(data) != length:
            raise TextError("incomplete-text", f"text {text_id!r} has {len(data)} of {length} bytes: send it again")
        if checksum(data) != expected.lower():
            raise TextError("checksum", f"text {text_id!r} has checksum {checksum(data)}, not {expected}: send it again")
        try:
            held = HeldText(data)
        except UnicodeDecodeError as error:
            raise TextError("bad-text", f"text {text_id!r} is not UTF-8 (byte {error.start})") from None
        with self._lock:
            self._held.pop(text_id, None)
            self._held[text_id] = held
            self._trim()
        return held

    def _trim(self) -> None:
        total = sum(len(t.data) for t in self._held.values())
        while len(self._held) > 1 and (len(self._held) > self.max_texts or total > self.max_bytes):
            _, dropped = self._held.popitem(last=False)
            total -= len(dropped.data)

    def get(self, text_id: str) -> HeldText:
        check_text_id(text_id)
        with self._lock:
            held = self._held.get(text_id)
            if held is None:
                raise TextError("unknown-text", f"text {text_id!r} is not held here: send it again")
            self._held.move_to_end(text_id)
            return held

    def forget(self, text_id: str) -> bool:
        check_text_id(text_id)
        with self._lock:
            return self._held.pop(text_id, None) is not None
