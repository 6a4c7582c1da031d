"""A private, bounded cache of rendered utterances.

A render is named by a hash of everything that shapes its sound: the spoken text, the
voice, the rate, the volume and the engine's version. Files live flat in one directory
of mode 0700 (by default under the user's cache directory), are written to a temporary
name and moved into place, so a reader never sees half a file and two renders of the same
text at once are safe. The cache is bounded in bytes; when it grows past the bound the
files used longest ago go first (a hit touches its file).

A render is its speech, ``KEY.wav``, and, when its engine said its phones, its mouth track,
``KEY.mouth.wav`` (``mouth``). The two are one entry: the mouth is moved into place before the
speech (a reader who finds the speech finds its mouth), touched, pinned, counted and evicted
with it.

A file handed out for a text is *pinned* to it until the text is released (forgotten,
replaced or dropped by the sidecar): SuperCollider reads the files of a whole text when it
renders offline, after asking for all its groups, so eviction must not take the early ones
meanwhile. Eviction skips pinned files, and the cache may then stay over its bound until
they are released.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import re
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import platformdirs

log = logging.getLogger("breather.cache")

DEFAULT_MAX_BYTES = 512 * 1024 * 1024
MOUTH_SUFFIX = ".mouth.wav"  # KEY.mouth.wav beside KEY.wav
_KEY = re.compile("[0-9a-f]{64}")  # a render key: a SHA-256 in lower-case hex


def mouth_path(speech: Path) -> Path:
    """The mouth track's file beside a render's speech file (which need not exist)."""
    return speech.with_name(speech.name.removesuffix(".wav") + MOUTH_SUFFIX)


def _is_speech(name: str) -> bool:
    key, dot, ext = name.partition(".")
    return ext == "wav" and _KEY.fullmatch(key) is not None


def default_cache_dir() -> Path:
    return Path(platformdirs.user_cache_dir("breather")) / "renders"


def render_key(**fields: object) -> str:
    """A stable hex name for the fields that shape a render."""
    blob = json.dumps(fields, sort_keys=True, ensure_ascii=False).encode("utf-8")
    return hashlib.sha256(blob).hexdigest()


class RenderCache:
    """WAV files by key, inside one private directory."""

    def __init__(self, directory: str | Path | None = None, max_bytes: int = DEFAULT_MAX_BYTES):
        self.directory = Path(directory) if directory is not None else default_cache_dir()
        self.directory.mkdir(mode=0o700, parents=True, exist_ok=True)
        os.chmod(self.directory, 0o700)
        self.directory = self.directory.resolve()
        self.max_bytes = max_bytes
        self._locks: dict[str, threading.Lock] = {}
        self._locks_guard = threading.Lock()
        self._evict_guard = threading.Lock()  # also guards the pins: a file is pinned or evicted, never both
        self._pins: dict[str, set[str]] = {}  # owner (a text id) -> the paths pinned to it
        self._over_bound_logged = False
        self._total = sum(size for _, _, size in self._entries())

    def path_for(self, key: str) -> Path:
        if not _KEY.fullmatch(key):
            raise ValueError(f"not a render key: {key!r}")
        path = self.directory / f"{key}.wav"
        assert path.parent == self.directory  # every path handed out lies inside the cache
        return path

    def temp_path_for(self, key: str) -> Path:
        return self.directory / f".{key}.{os.getpid()}.{threading.get_ident()}.tmp.wav"

    def mouth_temp_path_for(self, key: str) -> Path:
        return self.directory / f".{key}.{os.getpid()}.{threading.get_ident()}.tmp{MOUTH_SUFFIX}"

    @contextmanager
    def lock(self, key: str) -> Iterator[None]:
        """Serialize the renders of one key inside this process."""
        with self._locks_guard:
            lock = self._locks.setdefault(key, threading.Lock())
        with lock:
            yield

    def lookup(self, key: str, pin: str | None = None) -> Path | None:
        """The file of a key if the cache has it, touched (and pinned to ``pin``)."""
        path = self.path_for(key)
        with self._evict_guard:
            try:
                os.utime(path)
            except FileNotFoundError:
                return None
            with contextlib.suppress(FileNotFoundError):
                os.utime(mouth_path(path))
            self._pin(pin, path)
        return path

    def commit(self, key: str, temp: Path, pin: str | None = None, mouth_temp: Path | None = None) -> Path:
        """Move a finished temporary file, and its mouth track's if there is one, into place
        (pinned to ``pin``), then keep the bound."""
        path = self.path_for(key)
        size = temp.stat().st_size + (mouth_temp.stat().st_size if mouth_temp is not None else 0)
        with self._evict_guard:
            if mouth_temp is not None:
                os.replace(mouth_temp, mouth_path(path))
            else:
                with contextlib.suppress(FileNotFoundError):
                    os.remove(mouth_path(path))  # an older render's: not this one's
            os.replace(temp, path)
            self._pin(pin, path)
            self._total += size
            over = self._total > self.max_bytes
        if over:
            self.evict()
        return path

    def _pin(self, owner: str | None, path: Path) -> None:
        if owner is not None:
            self._pins.setdefault(owner, set()).add(str(path))

    def unpin(self, owner: str) -> bool:
        """Release the files pinned to an owner; True if the cache is over its bound (``evict`` then)."""
        with self._evict_guard:
            released = self._pins.pop(owner, None)
            return released is not None and self._total > self.max_bytes

    def pinned(self) -> set[str]:
        with self._evict_guard:
            return set().union(*self._pins.values())

    def _entries(self) -> list[tuple[int, str, int]]:
        """(time used, speech path, bytes of speech and mouth) of each render."""
        entries = []
        mouths: dict[str, int] = {}
        for entry in os.scandir(self.directory):
            if entry.name.startswith(".") or not entry.is_file():
                continue
            try:
                info = entry.stat()
            except FileNotFoundError:
                continue
            if entry.name.endswith(MOUTH_SUFFIX):
                mouths[entry.name.removesuffix(MOUTH_SUFFIX)] = info.st_size
            elif _is_speech(entry.name):
                entries.append((info.st_mtime_ns, entry.path, info.st_size))
        return [(used, path, size + mouths.get(Path(path).name.removesuffix(".wav"), 0))
                for used, path, size in entries]

    def evict(self) -> None:
        """Remove the unpinned files used longest ago until the cache is within its bound."""
        with self._evict_guard:
            entries = sorted(self._entries())
            total = sum(size for _, _, size in entries)
            pinned = set().union(*self._pins.values())
            for _, path, size in entries[:-1]:  # the newest file stays: it was just handed out
                if total <= self.max_bytes:
                    break
                if path in pinned:
                    continue
                try:
                    os.remove(path)
                    total -= size
                except FileNotFoundError:
                    pass
                with contextlib.suppress(FileNotFoundError):
                    os.remove(mouth_path(Path(path)))
            self._total = total
            over = total > self.max_bytes
            if over and not self._over_bound_logged:
                log.info("render cache holds %.1f MB, over its bound of %.1f MB: %d files are pinned by texts "
                         "in use", total / 1e6, self.max_bytes / 1e6, len(pinned))
            self._over_bound_logged = over
