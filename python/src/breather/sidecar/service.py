"""The sidecar's OSC service: texts in, breath groups out, rendered and measured.

Two threads share one UDP socket. The *receiving* thread reads every datagram as it comes
and answers pings at once; it does nothing slow, so that a ping is answered promptly even
under a flood. Every other request goes, in the order it came, to the *request* thread
through a bounded queue (``MAX_QUEUED_REQUESTS``; past it a datagram is dropped, as UDP
may). The request thread parses each request through ``protocol``, takes texts from the
inbox (local files of bounded size) and forgets them, so that a group asked for after a
text was loaded finds it, and hands breath groups, which take time (an index to build, a
render), to a pool of worker threads: at most ``MAX_PENDING_GROUPS`` of them wait or run at
once, and past that a group gets ``busy`` at once. Replies carry the request's id back and
leave from the service's own port (SuperCollider filters by it) to the sender's host, at
the sender's port or the reply port the request names. The protocol is
``python/PROTOCOL.md``.

Nothing in a request is ever run as code: arguments are checked for count and type, and
anything else gets ``/breather/error``; addresses are matched exactly, never as patterns.
The service keeps no state that SuperCollider cannot rebuild: the texts are SuperCollider's,
the renders are in the cache. The files rendered for a text stay pinned in the cache until
the text leaves the store.

With ``prefetch`` (``breather serve --prefetch N``) each group request also places the next
N groups of its text, with the same budget, and renders them on the TTS workers at once, so
that all of them are busy: when the next request comes, its group is in the cache or on its
way (the cache's lock per render makes the request wait for it, never render it twice). A
guess that misses (the next request's budget, varied by the seed, placed the group
otherwise) only costs TTS time; the groups are the same either way. Their sound is not,
quite: espeak-ng's sound of an utterance depends, by a few samples, on what the same process
said before, and with renders ahead which worker says what depends on timing. So
``breather render``, which must give the same take byte for byte, does not use it
(``takes.PREFETCH_GROUPS``). A Piper voice's sound depends only on the group and the request's
``seed`` (``piper_engine``), whichever worker says it.

It binds to loopback unless told otherwise twice: ``run`` refuses any other address (anyone
who reaches the port can ask for the groups of the texts it holds) unless ``allow_remote``
(``breather serve --allow-remote``), and then says on stderr that it serves the network.
"""

from __future__ import annotations

import contextlib
import faulthandler
import importlib
import io
import logging
import logging.handlers
import os
import queue
import signal
import socket
import stat
import sys
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import platformdirs
import psutil
from pythonosc.osc_packet import OscPacket

from breather import __version__
from breather.protocol import (
    MAX_TEXT_BYTES,
    REQUESTS,
    ErrorCode,
    ErrorReply,
    GroupReply,
    GroupRequest,
    Message,
    Ping,
    Pong,
    Request,
    RequestError,
    TextForget,
    TextForgotten,
    TextLoad,
    TextOk,
    check_style,
    is_loopback,
    parse_request,
    voice_for,
)
from breather.sidecar.groups import check_budget, parse_markers
from breather.sidecar.speech import SpeechRenderer
from breather.sidecar.syllables import check_language, count_word
from breather.sidecar.texts import MAX_HELD_BYTES, HeldText, Inbox, TextStore, check_text_id
from breather.sidecar.tts import VoiceSettings

log = logging.getLogger("breather.service")

MAX_SYLLABLES = 1000  # a longer group would not fit its reply in one datagram
# Groups waiting or being rendered at once. A character asks for its next group only when
# the last one has come back (the next offset is in the reply), so each character or
# offline render has about one group in flight, and 64 serves dozens of them. A request
# queued behind more would answer too late to be spoken: ``busy`` at once is better.
MAX_PENDING_GROUPS = 64
# Requests read but not yet handled. The request thread handles some 5,000 a second, so
# this is 50 ms of work at most, and at most 16 MB of datagrams (64 KB each at the most).
MAX_QUEUED_REQUESTS = 256
MAX_DATAGRAM = 65536  # the largest UDP payload: every datagram is read whole
RECEIVE_BUFFER = 4 * 1024 * 1024  # the kernel's buffer, beyond its small default: room for bursts
# The receiving thread reads up to this many datagrams each time it wakes (and waits for
# the interpreter's lock): under a flood, one wake-up per burst, not one per datagram.
READ_BATCH = 256
_PING_PREFIX = Ping.ADDRESS.encode() + b"\0"  # an OSC message to /breather/ping starts so
LOG_BYTES = 1024 * 1024  # one log file; three old ones are kept
LOG_BACKUPS = 3


def _request_id(args: tuple[Any, ...]) -> int:
    """A request's id, read before the request is checked: -1 if it has none."""
    if args and isinstance(args[0], int) and not isinstance(args[0], bool):
        return args[0]
    return -1


def _reply_target(sender: tuple[str, int], args: tuple[Any, ...]) -> tuple[str, int]:
    """Where a reply goes: the sender's host, at the reply port the request names, if it is one."""
    port = args[1] if len(args) > 1 else 0
    if isinstance(port, int) and not isinstance(port, bool) and 0 < port < 65536:
        return (sender[0], port)
    return sender


class SidecarService:
    """The OSC service; ``serve_forever`` until ``stop``."""

    def __init__(self, renderer: SpeechRenderer, inbox: Inbox, host: str = "127.0.0.1", port: int = 0,
                 workers: int = 4, max_held_bytes: int = MAX_HELD_BYTES, prefetch: int = 0):
        self.renderer = renderer
        self.inbox = inbox
        self.store = TextStore(max_held_bytes, on_release=self._release_text)
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        with contextlib.suppress(OSError):
            self.socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER)
        try:
            self.socket.bind((host, port))
        except OSError:
            self.socket.close()
            raise
        address: tuple[str, int] = self.socket.getsockname()
        self.host, self.port = address
        self.requests: queue.Queue[tuple[bytes, tuple[str, int]] | None] = queue.Queue(MAX_QUEUED_REQUESTS)
        self.pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="breather-group")
        self._group_slots = threading.BoundedSemaphore(MAX_PENDING_GROUPS)
        self.prefetch = prefetch
        self._prefetch_pool = ThreadPoolExecutor(max_workers=max(1, renderer.pool.size),
                                                 thread_name_prefix="breather-prefetch")
        # text id -> the groups queued: (start, end, budget, urgency, rate, voice, seed)
        self._prefetched: dict[str, set[tuple[int, int, float, float, float, str, int]]] = {}
        self._prefetch_guard = threading.Lock()
        self._refusing = False  # refusing groups as busy: logged once per burst
        self._dropped = 0  # datagrams dropped since the request queue was last free
        self._stopping = threading.Event()

    # --- replies -------------------------------------------------------------------------
    def _send(self, to: tuple[str, int], reply: Message) -> None:
        try:
            self.socket.sendto(reply.to_message().dgram, to)
        except OSError as error:
            log.warning("could not reply to %s: %s", to, error)

    # --- the receiving thread ------------------------------------------------------------
    def _read_datagrams(self) -> None:
        while not self._stopping.is_set():
            batch = [self.socket.recvfrom(MAX_DATAGRAM)]
            with contextlib.suppress(BlockingIOError):
                while len(batch) < READ_BATCH:
                    batch.append(self.socket.recvfrom(MAX_DATAGRAM, socket.MSG_DONTWAIT))
            for data, sender in batch:
                if data.startswith(_PING_PREFIX):
                    self._handle_datagram(data, sender)
                else:
                    self._queue_datagram(data, sender)

    def _queue_datagram(self, data: bytes, sender: tuple[str, int]) -> None:
        try:
            self.requests.put_nowait((data, sender))
        except queue.Full:
            if self._dropped == 0:
                log.warning("%d requests are queued: dropping more", MAX_QUEUED_REQUESTS)
            self._dropped += 1
            return
        if self._dropped:
            log.warning("dropped %d requests while the queue was full", self._dropped)
            self._dropped = 0

    # --- the request thread --------------------------------------------------------------
    def _handle_requests(self) -> None:
        while (item := self.requests.get()) is not None:
            self._handle_datagram(*item)

    def _handle_datagram(self, data: bytes, sender: tuple[str, int]) -> None:
        try:
            messages = [timed.message for timed in OscPacket(data).messages]
        except Exception as error:  # noqa: BLE001 - not OSC, or broken: dropped
            log.debug("dropped a datagram from %s: %s", sender, error)
            return
        for message in messages:
            self._receive(sender, message.address, tuple(message.params))

    def _receive(self, sender: tuple[str, int], address: str, args: tuple[Any, ...]) -> None:
        to = _reply_target(sender, args)
        try:
            self._handle(to, parse_request(address, args))
        except RequestError as error:
            where = f"{address}: " if address in REQUESTS else ""
            self._send(to, ErrorReply(_request_id(args), error.code, f"{where}{error}"))
        except Exception as error:  # noqa: BLE001 - the service stays up, whatever the request
            log.exception("%s failed", address)
            self._send(to, ErrorReply(_request_id(args), ErrorCode.INTERNAL, f"{address}: {error}"))

    def _handle(self, to: tuple[str, int], request: Request) -> None:
        match request:
            case Ping():
                self._send(to, Pong(request.id, __version__, os.getpid(), self.inbox.path, MAX_TEXT_BYTES))
            case TextLoad():
                data = self.inbox.take(request.file, request.length)  # the file is gone after this
                check_text_id(request.text_id)
                self.store.put(request.text_id, HeldText.from_bytes(data))
                self._send(to, TextOk(request.id, request.text_id, len(data)))
            case TextForget():
                held = self.store.forget(request.text_id)
                self._send(to, TextForgotten(request.id, request.text_id, 1 if held else 0))
            case GroupRequest():
                self._queue_group(to, request)

    def _queue_group(self, to: tuple[str, int], request: GroupRequest) -> None:
        try:
            check_budget(request.length_utterance, request.urgency_limit)
            markers = parse_markers(request.markers or None)
            check_language(request.lang or "en")
            settings = VoiceSettings(request.rate, request.volume, voice_for(request.voice, request.lang), request.seed)
            settings.check()
            style = check_style(request.style)
        except ValueError as error:
            raise RequestError(ErrorCode.BAD_REQUEST, str(error)) from None
        if request.length_utterance > MAX_SYLLABLES:
            raise RequestError(ErrorCode.BAD_REQUEST,
                               f"lengthUtterance {request.length_utterance:g} is over {MAX_SYLLABLES}")
        held = self.store.get(request.text_id)  # in order: a text loaded before this request is here
        if not self._group_slots.acquire(blocking=False):
            if not self._refusing:
                log.warning("%d groups are pending: refusing more as busy", MAX_PENDING_GROUPS)
                self._refusing = True
            raise RequestError(ErrorCode.BUSY, f"{MAX_PENDING_GROUPS} groups are pending already: "
                               "ask again when one has come back")
        self._refusing = False
        try:
            self.pool.submit(self._answer_group, to, request, held, markers, style, settings)
        except RuntimeError:  # the pool is shutting down
            self._group_slots.release()
            raise

    def _release_text(self, text_id: str) -> None:
        """A text left the store: its renders may be evicted again (on a worker: it takes time)."""
        with self._prefetch_guard:
            self._prefetched.pop(text_id, None)
        if self.renderer.cache.unpin(text_id):
            with contextlib.suppress(RuntimeError):  # shutting down: nothing to keep tidy
                self.pool.submit(self.renderer.cache.evict)

    # --- groups, on the workers ----------------------------------------------------------
    def _answer_group(self, to: tuple[str, int], request: GroupRequest, held: HeldText,
                      markers: tuple[str, ...], style: str, settings: VoiceSettings) -> None:
        reply: Message
        try:
            reply = self._group_reply(request, held, markers, style, settings)
        except RequestError as error:
            reply = ErrorReply(request.id, error.code, f"{request.ADDRESS}: {error}")
        except Exception as error:  # noqa: BLE001
            log.exception("%s failed", request.ADDRESS)
            reply = ErrorReply(request.id, ErrorCode.INTERNAL, f"{request.ADDRESS}: {error}")
        finally:
            self._group_slots.release()
        self._send(to, reply)

    def _group_reply(self, request: GroupRequest, held: HeldText, markers: tuple[str, ...], style: str,
                     settings: VoiceSettings) -> GroupReply:
        group, start, end = self.store.group_at(held, request.offset, request.length_utterance,
                                                request.urgency_limit, markers, request.lang or "en", style)
        if self.prefetch:
            self._prefetch_after(request, held, end, markers, style, settings)
        rendered = self.renderer.render(group.spoken, group.syllables, settings, pin=request.text_id)
        return GroupReply(request.id, request.text_id, rendered.status, start, end, group.syllables, group.brk,
                          group.spoken, rendered.path, float(rendered.duration), float(rendered.speech_start),
                          float(rendered.speech_end), rendered.message, rendered.mouth)

    def _prefetch_after(self, request: GroupRequest, held: HeldText, offset: int, markers: tuple[str, ...],
                        style: str, settings: VoiceSettings) -> None:
        """Place the next `prefetch` groups after `offset` with the request's budget and queue
        the renders of those not queued yet (see the module's words)."""
        budget = (request.length_utterance, request.urgency_limit, settings.rate, settings.voice, settings.seed)
        for _ in range(self.prefetch):
            if offset >= held.length:
                return
            try:
                group, start, end = held.group_at(offset, request.length_utterance, request.urgency_limit, markers,
                                                  request.lang or "en", style)
            except (RequestError, ValueError):
                return
            key = (start, end, *budget)
            with self._prefetch_guard:
                queued = self._prefetched.setdefault(request.text_id, set())
                fresh = key not in queued
                queued.add(key)
            if fresh:
                with contextlib.suppress(RuntimeError):  # shutting down
                    self._prefetch_pool.submit(self._prefetch_render, group.spoken, group.syllables, settings,
                                               request.text_id)
            offset = end

    def _prefetch_render(self, spoken: str, syllables: int, settings: VoiceSettings, text_id: str) -> None:
        try:
            self.renderer.render(spoken, syllables, settings, pin=text_id)
        except Exception:  # noqa: BLE001 - a guess that failed: the request itself will say why
            log.exception("prefetching a group failed")

    # --- life ----------------------------------------------------------------------------
    def serve_forever(self) -> None:
        """Read requests on this thread, handle them on another, until ``stop``."""
        # The receiving thread needs the interpreter's lock at once when a datagram comes:
        # other threads hand it over after 1 ms, not Python's default 5 ms.
        sys.setswitchinterval(0.001)
        handler = threading.Thread(target=self._handle_requests, name="breather-requests")
        handler.start()
        try:
            self._read_datagrams()
        finally:
            self.requests.put(None)
            handler.join()
            self.close()

    def close(self) -> None:
        """Free the socket, the workers, the TTS processes and the inbox."""
        self.pool.shutdown(wait=False, cancel_futures=True)
        self._prefetch_pool.shutdown(wait=False, cancel_futures=True)
        self.socket.close()
        self.renderer.close()
        self.inbox.close()

    def stop(self) -> None:
        """Make ``serve_forever`` return; from any thread or a signal handler."""
        if not self._stopping.is_set():
            self._stopping.set()
            with contextlib.suppress(OSError):  # wake the receiving thread with an empty datagram
                self.socket.sendto(b"", (self.host, self.port))

    def stop_on_signals(self) -> None:
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, lambda *_: self.stop())

    def stop_when_parent_exits(self, parent_pid: int) -> None:
        """Exit when the process that started us (sclang) is gone."""
        def watch() -> None:
            while not self._stopping.wait(0.5):
                if not psutil.pid_exists(parent_pid):
                    log.warning("parent process %d is gone: stopping", parent_pid)
                    self.stop()
                    return
        threading.Thread(target=watch, daemon=True, name="breather-parent-watch").start()


# --- the process around the service (breather serve) -----------------------------------
class StartError(Exception):
    """The service could not start (an inbox, a port or a log it cannot use); the message says why."""


def run(make_renderer: Callable[[bool], SpeechRenderer], host: str = "127.0.0.1", port: int = 0, *,
        prefetch: int = 0, inbox: Path | None = None, log_file: Path | None = None, parent_pid: int | None = None,
        tts_after_stdin: bool = False, allow_remote: bool = False) -> None:
    """``breather serve``: start the service in this process and serve until a signal, or until
    `parent_pid` is gone. `make_renderer(start)` makes the renderer (its TTS workers started at
    once if `start`); with `tts_after_stdin` they start only once stdin is closed. Prints the
    line sclang waits for on stdout; raises StartError before serving if it cannot start, or if
    `host` is not a loopback address and not `allow_remote`."""
    if not is_loopback(host):
        if not allow_remote:
            raise StartError(f"refusing to serve on {host}, which other machines may reach: anyone who reaches it "
                             "can ask for the groups of the texts it holds; bind to 127.0.0.1, or pass "
                             "--allow-remote to serve the network")
        print(f"breather: warning: serving on {host} (--allow-remote): anyone who reaches its port can send "
              "requests and read the groups of the texts it holds", file=sys.stderr, flush=True)
    close_inherited_sockets()  # first: sclang's UDP port must not stay open in us
    renderer = make_renderer(not tts_after_stdin)
    inbox_dir = inbox if inbox is not None else renderer.cache.directory / "inbox"
    try:
        texts = Inbox(inbox_dir)
    except OSError as error:
        renderer.close()
        raise StartError(f"cannot use inbox {inbox_dir}: {error.strerror or error}") from None
    try:
        service = SidecarService(renderer, texts, host, port, prefetch=prefetch)
    except OSError as error:
        renderer.close()
        texts.close()
        raise StartError(f"cannot listen on {host}:{port}: {error.strerror or error}") from None
    log_path = log_file if log_file is not None else default_log_path(service.port)
    if renderer.start_error:
        print(f"breather: warning: {renderer.start_error}; groups get estimated durations", file=sys.stderr)
    try:
        start_log(log_path, private_folder=log_file is None)
    except OSError as error:
        service.close()
        raise StartError(f"cannot write the log {log_path}: {error.strerror or error}") from None
    serve_log = logging.getLogger("breather.serve")
    serve_log.info("breather %s serving on %s:%d (pid %d), inbox %s, log %s", __version__, service.host,
                   service.port, os.getpid(), texts.path, log_path)
    if renderer.start_error:
        serve_log.warning("%s; groups get estimated durations", renderer.start_error)
    service.stop_on_signals()
    if tts_after_stdin:
        threading.Thread(target=_start_after_stdin, args=(renderer, serve_log), daemon=True).start()
    else:
        threading.Thread(target=_warm_up, daemon=True).start()
    if parent_pid is not None:
        service.stop_when_parent_exits(parent_pid)
    try:
        print(f"breather: serving on {service.host}:{service.port} (pid {os.getpid()}, log {log_path})", flush=True)
    except BrokenPipeError:  # nobody reads our output; serve all the same
        sys.stdout = open(os.devnull, "w")
    service.serve_forever()


def _warm_up() -> None:
    """Load now what the first group needs: the pronouncing dictionary (11 MiB, 0.2 s);
    soundfile and numpy (measure imports them where it uses them); num2words and pyphen
    (normalize and syllables: for numbers, and for words the dictionary does not list)."""
    count_word("warm")
    for module in ("soundfile", "num2words", "pyphen", "breather.sidecar.mouth"):
        importlib.import_module(module)


def _start_after_stdin(renderer: SpeechRenderer, serve_log: logging.Logger) -> None:
    """``serve --tts-after-stdin``: once stdin is closed, warm up and start the TTS workers."""
    sys.stdin.buffer.read()
    threading.Thread(target=_warm_up, daemon=True).start()
    renderer.pool.start()
    if renderer.start_error:
        serve_log.warning("%s; groups get estimated durations", renderer.start_error)


def close_inherited_sockets() -> list[int]:
    """Close every socket this process inherited, and say which descriptors they were.

    sclang starts the sidecar while it holds its own UDP port (57120 on 0.0.0.0): a copy of
    that socket in the sidecar would keep the port bound after sclang quits. Call this first,
    before the process opens sockets of its own.
    """
    try:
        descriptors = [int(name) for name in os.listdir("/proc/self/fd")]
    except FileNotFoundError:  # no /proc: try the usual range
        descriptors = list(range(3, 1024))
    closed = []
    for fd in descriptors:
        if fd < 3:
            continue
        try:
            if stat.S_ISSOCK(os.fstat(fd).st_mode):
                os.close(fd)
                closed.append(fd)
        except OSError:  # not open (the listing's own descriptor is closed by now)
            continue
    return closed


def default_log_path(port: int) -> Path:
    return Path(platformdirs.user_state_dir("breather")) / f"sidecar-{port}.log"


class _PrivateRotatingLog(logging.handlers.RotatingFileHandler):
    """A rotated log, mode 0600, whose current file also receives the process's stderr.

    With stderr in the log, what the logging module never sees (an uncaught exception, a
    fatal error's traceback from faulthandler, a TTS process's complaint) is kept too.
    """

    def _open(self) -> io.TextIOWrapper:
        fd = os.open(self.baseFilename, os.O_WRONLY | os.O_CREAT | os.O_APPEND | os.O_CLOEXEC, 0o600)
        os.fchmod(fd, 0o600)
        return open(fd, "a", encoding=self.encoding, errors=self.errors)

    def take_stderr(self) -> None:
        if self.stream is not None:
            sys.stderr.flush()
            os.dup2(self.stream.fileno(), 2)

    def doRollover(self) -> None:  # logging's name for it
        super().doRollover()
        self.take_stderr()


def start_log(path: Path, private_folder: bool) -> None:
    """Log to a rotated file at INFO, and send stderr there; ``private_folder``: make its folder 0700."""
    path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    if private_folder:
        os.chmod(path.parent, 0o700)
    handler = _PrivateRotatingLog(path, maxBytes=LOG_BYTES, backupCount=LOG_BACKUPS, encoding="utf-8")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    for old in root.handlers[:]:  # the command line's stderr handler: stderr is the log now
        root.removeHandler(old)
    root.addHandler(handler)
    root.setLevel(logging.INFO)
    handler.take_stderr()
    faulthandler.enable(file=sys.stderr)
