"""Texts the sidecar holds for SuperCollider, handed over as files, and their breath groups.

The sidecar always runs on the client's machine, so a text does not travel in datagrams:
the client writes it into the service's private inbox (a folder of mode 0700) and names the
file in ``/breather/text/load``. ``Inbox.take`` reads the file and deletes it, whatever
becomes of the text.

Offsets on the wire are UTF-8 byte offsets, because that is how sclang indexes its Strings;
the parser works in characters. ``HeldText`` keeps only the characters, and converts
offsets through a sparse table: the byte offset of every ``CHECKPOINT_CHARS``-th character,
from which any other is found by encoding at most that many characters. (A table for every
character cost some 25 bytes per byte of text.) An ASCII text needs no table.

The store is bounded by the memory its texts really take, characters and breath-group
indexes together (``HeldText.held_bytes``), and by a count; it drops the texts used least
recently. SuperCollider holds the authoritative copy, so a text the store let go is simply
sent again when the sidecar answers "unknown text".
"""

from __future__ import annotations

import bisect
import contextlib
import os
import stat
import sys
import threading
from array import array
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import Any

from breather.protocol import DEFAULT_STYLE, MAX_TEXT_BYTES, ErrorCode, RequestError
from breather.sidecar.groups import BreathGroup, TextIndex

MAX_TEXT_ID = 128
# One byte offset kept per this many characters: 8 bytes of table per 1024 characters, and
# a conversion encodes at most 1023 characters (a few microseconds).
CHECKPOINT_CHARS = 1024
# What the store may hold, characters and indexes: a breath-group index takes some 30 bytes
# per byte of text (groups.TextIndex), so this is about 8 MB of indexed text.
MAX_HELD_BYTES = 256 * 1024 * 1024
MAX_TEXTS = 256
# Indexes kept per text, one per (markers, language) asked for: a character rarely changes them.
MAX_INDEXES = 2


def check_text_id(text_id: str) -> None:
    if not text_id or len(text_id) > MAX_TEXT_ID or not all(c.isalnum() or c in "-_.:" for c in text_id):
        raise RequestError(ErrorCode.BAD_REQUEST, f"text id {text_id[:MAX_TEXT_ID]!r} must be 1 to {MAX_TEXT_ID} "
                           "letters, digits or - _ . :")


def check_file_name(name: str) -> None:
    """A file in the inbox is named by a bare name: no folder, no way out of the inbox, not hidden."""
    if not name or len(name) > 255 or "/" in name or "\0" in name or name.startswith("."):
        raise RequestError(ErrorCode.BAD_REQUEST, f"file {name[:100]!r} must be a bare file name in the inbox "
                           "(no '/', not starting with '.')")


class Inbox:
    """The private folder texts are handed over in; its path goes to clients in the pong.

    It is made with mode 0700 when missing; a folder that exists must have that mode and
    belong to the user already.
    """

    def __init__(self, directory: str | Path):
        path = Path(directory).resolve()
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
        # Files are opened relative to this descriptor: renaming or replacing the folder
        # afterwards cannot make the service read from anywhere else.
        self.fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC)
        info = os.fstat(self.fd)
        if info.st_uid != os.getuid() or stat.S_IMODE(info.st_mode) != 0o700:
            os.close(self.fd)  # a folder others may enter or write to is refused, not changed
            raise PermissionError(f"inbox {path} must be a folder of mode 0700 owned by you")
        self.path = str(path)

    def close(self) -> None:
        os.close(self.fd)

    def take(self, name: str, length: int) -> bytes:
        """The bytes of the file ``name``, which must hold ``length`` bytes; the file is deleted."""
        check_file_name(name)
        try:
            if length < 0:
                raise RequestError(ErrorCode.BAD_REQUEST, f"length {length} is negative")
            return self._read(name, length)
        finally:
            with contextlib.suppress(OSError):  # gone already, or a folder: left alone
                os.unlink(name, dir_fd=self.fd)

    def _read(self, name: str, length: int) -> bytes:
        try:
            # O_NOFOLLOW: a symbolic link is refused, not followed; O_NONBLOCK: a FIFO cannot stall us.
            fd = os.open(name, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, dir_fd=self.fd)
        except FileNotFoundError:
            raise RequestError(ErrorCode.BAD_TEXT, f"there is no file {name!r} in the inbox {self.path}") from None
        except OSError as error:
            raise RequestError(ErrorCode.BAD_TEXT, f"cannot open {name!r} in the inbox: {error.strerror}") from None
        try:
            info = os.fstat(fd)
            if not stat.S_ISREG(info.st_mode):
                raise RequestError(ErrorCode.BAD_TEXT, f"{name!r} in the inbox is not a regular file")
            if info.st_size > MAX_TEXT_BYTES:
                raise RequestError(ErrorCode.TOO_LARGE, f"{name!r} holds {info.st_size} bytes, over the limit "
                                   f"of {MAX_TEXT_BYTES} bytes (maxTextBytes)")
            with open(fd, "rb", closefd=False) as handle:
                data = handle.read(MAX_TEXT_BYTES + 1)  # + 1: a file still growing is caught too
        finally:
            os.close(fd)
        if len(data) > MAX_TEXT_BYTES:
            raise RequestError(ErrorCode.TOO_LARGE, f"{name!r} holds over {MAX_TEXT_BYTES} bytes, the limit "
                               "(maxTextBytes)")
        if len(data) != length:
            raise RequestError(ErrorCode.BAD_TEXT, f"{name!r} holds {len(data)} bytes, not the {length} the "
                               "request said: write the whole file before sending the request")
        return data


def _size_of(value: Any, shared: object) -> int:
    """Bytes an index's attribute takes, its elements included; ``shared`` is counted elsewhere."""
    if value is shared:
        return 0
    if isinstance(value, (list, tuple)):
        return sys.getsizeof(value) + sum(map(sys.getsizeof, value))
    if isinstance(value, dict):
        return sys.getsizeof(value) + sum(_size_of(k, shared) + _size_of(v, shared) for k, v in value.items())
    return sys.getsizeof(value)  # str, bytes, array, numbers: their buffers are inside


class HeldText:
    """One whole text: its characters, byte length, offset checkpoints and group indexes."""

    def __init__(self, text: str, length: int):
        self.text = text
        self.length = length  # in UTF-8 bytes
        self._checkpoints = array("Q")  # the byte offset of every CHECKPOINT_CHARS-th character
        if not text.isascii():
            offset = 0
            for at in range(0, len(text), CHECKPOINT_CHARS):
                self._checkpoints.append(offset)
                offset += len(text[at:at + CHECKPOINT_CHARS].encode("utf-8"))
        self._indexes: OrderedDict[tuple[tuple[str, ...], str], tuple[TextIndex, int]] = OrderedDict()
        self._lock = threading.Lock()
        self.held_bytes = self._own_bytes()

    @classmethod
    def from_bytes(cls, data: bytes) -> HeldText:
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as error:
            raise RequestError(ErrorCode.BAD_TEXT, f"the text is not UTF-8 (byte {error.start})") from None
        if "\0" in text:  # an OSC string ends at a NUL: no group could carry its words
            raise RequestError(ErrorCode.BAD_TEXT, f"the text holds a NUL character (byte {data.index(0)})")
        return cls(text, len(data))

    def _own_bytes(self) -> int:
        return sys.getsizeof(self.text) + sys.getsizeof(self._checkpoints)

    def index(self, markers: tuple[str, ...], lang: str) -> TextIndex:
        """The breath-group index for these markers and language, built once."""
        key = (markers, lang)
        with self._lock:
            if key in self._indexes:
                self._indexes.move_to_end(key)
            else:
                index = TextIndex(self.text, markers, lang)
                self._indexes[key] = (index, sum(_size_of(v, self.text) for v in vars(index).values()))
                while len(self._indexes) > MAX_INDEXES:
                    self._indexes.popitem(last=False)
                self.held_bytes = self._own_bytes() + sum(size for _, size in self._indexes.values())
            return self._indexes[key][0]

    def byte_offset(self, char_offset: int) -> int:
        if not self._checkpoints:  # ASCII: the two agree
            return char_offset
        if char_offset == len(self.text):
            return self.length
        block = char_offset // CHECKPOINT_CHARS
        return self._checkpoints[block] + len(self.text[block * CHECKPOINT_CHARS:char_offset].encode("utf-8"))

    def char_offset(self, byte_offset: int) -> int:
        """The character at a byte offset, or ``bad-offset`` if the offset falls inside one."""
        if not self._checkpoints:
            return byte_offset
        if byte_offset == self.length:
            return len(self.text)
        block = bisect.bisect_right(self._checkpoints, byte_offset) - 1
        first = block * CHECKPOINT_CHARS
        encoded = self.text[first:first + CHECKPOINT_CHARS].encode("utf-8")
        try:
            # The bytes before the offset decode whole only if it falls between two characters.
            return first + len(encoded[:byte_offset - self._checkpoints[block]].decode("utf-8"))
        except UnicodeDecodeError:
            raise RequestError(ErrorCode.BAD_OFFSET, f"byte offset {byte_offset} falls inside a character") from None

    def group_at(self, byte_offset: int, length_utterance: float, urgency_limit: float,
                 markers: tuple[str, ...], lang: str, style: str = DEFAULT_STYLE) -> tuple[BreathGroup, int, int]:
        """The group starting at a byte offset, placed in ``style``, with its byte start and end."""
        if not 0 <= byte_offset < self.length:
            raise RequestError(ErrorCode.BAD_OFFSET,
                               f"byte offset {byte_offset} is outside the text ({self.length} bytes)")
        start = self.char_offset(byte_offset)
        try:
            group = self.index(markers, lang).next_group(start, length_utterance, urgency_limit, style)
        except ValueError:  # the only one left: not a boundary (range and budget were checked)
            raise RequestError(ErrorCode.BAD_OFFSET, f"byte offset {byte_offset} is not a group boundary (it "
                               "falls inside a word or the white space after it)") from None
        return group, byte_offset, self.byte_offset(group.end)


class TextStore:
    """Held texts by id, the most recently used kept, within a bound of bytes and a count.

    ``on_release(text_id)`` is called when a text leaves the store: forgotten, replaced or
    dropped to keep the bound (the service then unpins its renders).
    """

    def __init__(self, max_bytes: int = MAX_HELD_BYTES, max_texts: int = MAX_TEXTS,
                 on_release: Callable[[str], None] | None = None):
        self.max_bytes = max_bytes
        self.max_texts = max_texts
        self.on_release = on_release
        self._held: OrderedDict[str, HeldText] = OrderedDict()
        self._lock = threading.Lock()

    def put(self, text_id: str, held: HeldText) -> None:
        """Hold a text under an id, replacing what the id held."""
        check_text_id(text_id)
        with self._lock:
            replaced = self._held.pop(text_id, None)
            self._held[text_id] = held
        if replaced is not None:
            self._released(text_id)
        self.trim()

    def get(self, text_id: str) -> HeldText:
        check_text_id(text_id)
        with self._lock:
            held = self._held.get(text_id)
            if held is None:
                raise RequestError(ErrorCode.UNKNOWN_TEXT, f"text {text_id!r} is not held here: send it again")
            self._held.move_to_end(text_id)
            return held

    def forget(self, text_id: str) -> bool:
        check_text_id(text_id)
        with self._lock:
            held = self._held.pop(text_id, None) is not None
        if held:
            self._released(text_id)
        return held

    def group_at(self, held: HeldText, byte_offset: int, length_utterance: float, urgency_limit: float,
                 markers: tuple[str, ...], lang: str, style: str = DEFAULT_STYLE) -> tuple[BreathGroup, int, int]:
        """``held.group_at``, then the bound kept: a new index takes memory."""
        found = held.group_at(byte_offset, length_utterance, urgency_limit, markers, lang, style)
        self.trim()
        return found

    def held_bytes(self) -> int:
        with self._lock:
            return sum(held.held_bytes for held in self._held.values())

    def trim(self) -> None:
        """Drop the texts used least recently until the rest fit; the newest always stays."""
        dropped = []
        with self._lock:
            total = sum(held.held_bytes for held in self._held.values())
            while len(self._held) > 1 and (len(self._held) > self.max_texts or total > self.max_bytes):
                text_id, held = self._held.popitem(last=False)
                total -= held.held_bytes
                dropped.append(text_id)
        for text_id in dropped:
            self._released(text_id)

    def _released(self, text_id: str) -> None:
        if self.on_release is not None:
            self.on_release(text_id)
