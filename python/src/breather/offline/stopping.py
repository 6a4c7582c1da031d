"""How a take stops before its end: a signal, and the sclang sessions it has running.

``breather render``, ``batch`` and ``demo`` run sclang sessions (``takes.run_sclang``), each
in threads of their own under ``batch --workers``. SIGTERM (what job systems send) and SIGHUP
(a closed terminal) stop them as Ctrl-C does: ``handle_signals`` makes each raise `Stopped` in
the main thread, as SIGINT raises KeyboardInterrupt, so that every ``finally`` runs. Whatever
the main thread was waiting for, ``stopping_all`` then asks every running session to stop:
its sclang finds the stop file in its work folder (BreatherParentWatch) and exits through its
ShutDown, which ends its NRT scsynth (or quits the demo's server); one that does not within
STOP_GRACE is terminated. A session stopped so raises Stopped in its own thread too, which
the batch's retries of failed sessions let through.
"""

from __future__ import annotations

import contextlib
import signal
import subprocess
import threading
from collections.abc import Iterator
from pathlib import Path
from types import FrameType

# The signals that stop a take as SIGINT does.
STOPPING_SIGNALS = (signal.SIGTERM, signal.SIGHUP)
# The file whose presence in a session's work folder tells its sclang to stop (BreatherParentWatch).
STOP_FILE = "stop"
# The environment variables that tell a session's sclang what to watch (BreatherParentWatch).
PARENT_PID_VARIABLE, STOP_FILE_VARIABLE = "BREATHER_PARENT_PID", "BREATHER_STOP_FILE"
# Seconds a session's sclang has to stop by itself (it looks twice a second), and then to end
# once terminated, before it is killed.
STOP_GRACE = 5.0
TERMINATE_GRACE = 10.0


class Stopped(BaseException):
    """A stopping signal came (or another thread's did): a BaseException, as KeyboardInterrupt is,
    so that what catches Exception (a failed session retried) lets it through."""

    def __init__(self, signum: int):
        super().__init__(f"stopped by {signal.Signals(signum).name}")
        self.signum = signum


class _Sessions:
    """The sclang sessions running, each with its stop file, and whether they are all to stop."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._running: dict[subprocess.Popen[str], Path] = {}
        self.stopping: Stopped | None = None

    def add(self, proc: subprocess.Popen[str], stop_file: Path) -> None:
        with self._lock:
            self._running[proc] = stop_file
        if self.stopping is not None:  # a session that started as the others were stopped
            self.ask(stop_file)

    def remove(self, proc: subprocess.Popen[str]) -> None:
        with self._lock:
            self._running.pop(proc, None)

    def stop_all(self, why: Stopped) -> None:
        self.stopping = self.stopping or why
        with self._lock:
            files = list(self._running.values())
        for stop_file in files:
            self.ask(stop_file)

    @staticmethod
    def ask(stop_file: Path) -> None:
        with contextlib.suppress(OSError):  # its folder gone: the session has ended
            stop_file.touch()


SESSIONS = _Sessions()


@contextlib.contextmanager
def stopping_all(why: BaseException) -> Iterator[None]:
    """Ask every running session to stop, because of `why` (Stopped; anything else, Ctrl-C's
    KeyboardInterrupt among them, as SIGINT), while the caller waits for them to end."""
    SESSIONS.stop_all(why if isinstance(why, Stopped) else Stopped(signal.SIGINT))
    try:
        yield
    finally:
        SESSIONS.stopping = None


def end_session(proc: subprocess.Popen[str], stop_file: Path) -> None:
    """Stop one session: its sclang asked first (see the module), then terminated, then killed.
    (`timeout` runs sclang in a process group of its own, which the terminal's SIGINT does not
    reach; SIGTERM to `timeout` passes on to sclang, which it ends at once.)"""
    SESSIONS.ask(stop_file)
    for wait, then in ((STOP_GRACE, proc.terminate), (TERMINATE_GRACE, proc.kill)):
        try:
            proc.wait(timeout=wait)
            return
        except subprocess.TimeoutExpired:
            then()
    proc.wait()


@contextlib.contextmanager
def session(proc: subprocess.Popen[str], stop_file: Path) -> Iterator[None]:
    """While a session runs: it is stopped with the others; when what waits for it fails (a
    signal in this thread), it is ended; when it was stopped, Stopped is raised here too."""
    SESSIONS.add(proc, stop_file)
    try:
        yield
    except BaseException:
        end_session(proc, stop_file)
        raise
    finally:
        SESSIONS.remove(proc)
    if SESSIONS.stopping is not None:
        raise SESSIONS.stopping


@contextlib.contextmanager
def handle_signals() -> Iterator[None]:
    """SIGTERM and SIGHUP raise Stopped in the main thread; after the first stopping signal
    (SIGINT too), the others are ignored, so that the clean-up they started is not cut short.
    Their handlers are put back at the end."""
    stopping = False

    def stop(signum: int, _: FrameType | None) -> None:
        nonlocal stopping
        if stopping:
            return
        stopping = True
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise Stopped(signum)

    signals = (*STOPPING_SIGNALS, signal.SIGINT)
    previous = {sig: signal.signal(sig, stop) for sig in signals}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
