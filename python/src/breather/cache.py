"""A private, bounded cache of rendered utterances.

A render is named by a hash of everything that shapes its sound: the spoken text, the
voice, the rate, the volume and the engine's version. Files live flat in one directory
of mode 0700 (by default under the user's cache directory), are written to a temporary
name and moved into place, so a reader never sees half a file and two renders of the same
text at once are safe. The cache is bounded in bytes; when it grows past the bound the
files used longest ago go first (a hit touches its file).
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

DEFAULT_MAX_BYTES = 512 * 1024 * 1024


def default_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "breather" / "renders"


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
        self._evict_guard = threading.Lock()
        self._total = sum(size for _, _, size in self._entries())

    def path_for(self, key: str) -> Path:
        if len(key) != 64 or any(c not in "0123456789abcdef" for c in key):
            raise ValueError(f"not a render key: {key!r}")
        path = self.directory / f"{key}.wav"
        assert path.parent == self.directory  # every path handed out lies inside the cache
        return path

    def temp_path_for(self, key: str) -> Path:
        return self.directory / f".{key}.{os.getpid()}.{threading.get_ident()}.tmp.wav"

    @contextmanager
    def lock(self, key: str) -> Iterator[None]:
        """Serialize the renders of one key inside this process."""
        with self._locks_guard:
            lock = self._locks.setdefault(key, threading.Lock())
        with lock:
            yield

    def lookup(self, key: str) -> Path | None:
        path = self.path_for(key)
        try:
            os.utime(path)
        except FileNotFoundError:
            return None
        return path

    def commit(self, key: str, temp: Path) -> Path:
        """Move a finished temporary file into place, then keep the cache within bounds."""
        path = self.path_for(key)
        size = temp.stat().st_size
        os.replace(temp, path)
        with self._evict_guard:
            self._total += size
            over = self._total > self.max_bytes
        if over:
            self.evict()
        return path

    def _entries(self) -> list[tuple[int, str, int]]:
        entries = []
        for entry in os.scandir(self.directory):
            if entry.name.endswith(".wav") and not entry.name.startswith("."):
                try:
                    info = entry.stat()
                except FileNotFoundError:
                    continue
                entries.append((info.st_mtime_ns, entry.path, info.st_size))
        return entries

    def evict(self) -> None:
        """Remove the files used longest ago until the cache is within its bound."""
        with self._evict_guard:
            entries = sorted(self._entries())
            total = sum(size for _, _, size in entries)
            for _, path, size in entries[:-1]:  # the newest file stays: it was just handed out
                if total <= self.max_bytes:
                    break
                try:
                    os.remove(path)
                    total -= size
                except FileNotFoundError:
                    pass
            self._total = total
