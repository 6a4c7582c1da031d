"""The sidecar's OSC service: texts in, breath groups out, rendered and measured.

One UDP socket (python-osc) receives every request in order, so the pieces of a text,
its end and the requests that follow are handled in the order they were sent. Requests
that take time, the breath groups, run on a thread pool, so that a slow render never
delays a ping. Every request carries an id that its reply carries back, and replies
leave from the service's own port (SuperCollider filters by it) to the sender's host, at
the sender's port or the reply port the request names. The addresses, their arguments
and their replies are listed in ``python/PROTOCOL.md``.

Nothing in a request is ever run as code: arguments are checked for count and type, and
anything else gets ``/breather/error``. The service keeps no state that SuperCollider
cannot rebuild: the texts are SuperCollider's, the renders are in the cache.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import socket
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Callable

from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_message_builder import OscMessageBuilder
from pythonosc.osc_server import BlockingOSCUDPServer

from breather import __version__
from breather.groups import check_budget, parse_markers
from breather.speech import SpeechRenderer
from breather.syllables import check_language
from breather.texts import TextError, TextStore
from breather.tts import VoiceSettings

log = logging.getLogger("breather.service")

MAX_SYLLABLES = 1000  # a longer group would not fit its reply in one datagram


class RequestError(ValueError):
    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code = code


def _arguments(args: tuple[Any, ...], types: str, names: str) -> list[Any]:
    """Check a request's arguments against a type string: i int, f number, s string, b blob."""
    expected = names.split()
    if len(args) != len(types):
        raise RequestError("bad-request", f"expected {len(types)} arguments ({names}), got {len(args)}")
    out: list[Any] = []
    for value, kind, name in zip(args, types, expected):
        if kind == "i" and isinstance(value, int) and not isinstance(value, bool):
            out.append(value)
        elif kind == "f" and isinstance(value, (int, float)) and not isinstance(value, bool):
            out.append(float(value))
        elif kind == "s" and isinstance(value, str):
            out.append(value)
        elif kind == "b" and isinstance(value, (bytes, bytearray)):
            out.append(bytes(value))
        else:
            wanted = {"i": "an int", "f": "a number", "s": "a string", "b": "a blob"}[kind]
            raise RequestError("bad-request", f"{name} must be {wanted}, not {type(value).__name__}")
    return out


class _Server(BlockingOSCUDPServer):
    max_packet_size = 65536  # socketserver's default of 8192 would cut text pieces short

    def server_bind(self) -> None:
        # Room for bursts (the pieces of a long text) beyond the kernel's small default.
        with contextlib.suppress(OSError):
            self.socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)
        super().server_bind()

    def handle_error(self, request: Any, client_address: Any) -> None:
        log.warning("dropped a datagram from %s: %s", client_address, sys.exc_info()[1])


class SidecarService:
    """The OSC service; ``serve_forever`` until ``stop``."""

    def __init__(self, renderer: SpeechRenderer, host: str = "127.0.0.1", port: int = 0,
                 store: TextStore | None = None, workers: int = 4):
        self.renderer = renderer
        self.store = store or TextStore()
        self.dispatcher = Dispatcher(strict_timing=False)  # a future time tag must not stall us
        routes: dict[str, Callable[..., None]] = {
            "/breather/ping": self._ping,
            "/breather/text/piece": self._text_piece,
            "/breather/text/end": self._text_end,
            "/breather/text/forget": self._text_forget,
            "/breather/group": self._group,
        }
        for address, handler in routes.items():
            self.dispatcher.map(address, self._guarded(address, handler), needs_reply_address=True)
        self.dispatcher.set_default_handler(self._unknown, needs_reply_address=True)
        self.server = _Server((host, port), self.dispatcher)
        self.host, self.port = self.server.server_address[:2]
        self.pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="breather-group")
        self._stopping = threading.Event()

    # --- replies -------------------------------------------------------------------------
    def _send(self, to: tuple[str, int], address: str, *args: Any) -> None:
        builder = OscMessageBuilder(address)
        for value in args:
            kind = "i" if isinstance(value, int) else "f" if isinstance(value, float) else "s"
            builder.add_arg(value, kind)
        try:
            self.server.socket.sendto(builder.build().dgram, to)
        except OSError as error:
            log.warning("could not reply to %s: %s", to, error)

    def _error(self, to: tuple[str, int], request_id: int, code: str, message: str) -> None:
        self._send(to, "/breather/error", request_id, code, message)

    @staticmethod
    def _reply_address(sender: tuple[str, int], reply_port: int) -> tuple[str, int]:
        if reply_port == 0:
            return sender
        if not 0 < reply_port < 65536:
            raise RequestError("bad-request", f"reply port {reply_port} is not 0 or 1..65535")
        return (sender[0], reply_port)

    def _guarded(self, address: str, handler: Callable[..., None]) -> Callable[..., None]:
        def run(sender: tuple[str, int], _address: str, *args: Any) -> None:
            request_id = args[0] if args and isinstance(args[0], int) and not isinstance(args[0], bool) else -1
            to = sender
            try:
                if len(args) < 2 or request_id == -1 or not isinstance(args[1], int):
                    raise RequestError("bad-request", f"{address} takes an int request id and an int reply port first")
                to = self._reply_address(sender, args[1])
                handler(to, request_id, args[2:])
            except (RequestError, TextError) as error:
                self._error(to, request_id, error.code, f"{address}: {error}")
            except Exception as error:  # noqa: BLE001 - the service stays up, whatever the request
                log.exception("%s failed", address)
                self._error(to, request_id, "internal", f"{address}: {error}")
        return run

    def _unknown(self, sender: tuple[str, int], address: str, *args: Any) -> None:
        request_id = args[0] if args and isinstance(args[0], int) and not isinstance(args[0], bool) else -1
        to = sender
        if len(args) > 1 and isinstance(args[1], int) and not isinstance(args[1], bool) and 0 <= args[1] < 65536:
            to = self._reply_address(sender, args[1])
        self._error(to, request_id, "unknown-address", f"no such address: {address[:200]}")

    # --- requests ------------------------------------------------------------------------
    def _ping(self, to: tuple[str, int], request_id: int, args: tuple[Any, ...]) -> None:
        _arguments(args, "", "")
        self._send(to, "/breather/pong", request_id, __version__, os.getpid())

    def _text_piece(self, to: tuple[str, int], request_id: int, args: tuple[Any, ...]) -> None:
        text_id, offset, piece = _arguments(args, "sib", "textId offset bytes")
        self.store.add_piece(text_id, offset, piece)

    def _text_end(self, to: tuple[str, int], request_id: int, args: tuple[Any, ...]) -> None:
        text_id, length, expected = _arguments(args, "sis", "textId length checksum")
        held = self.store.finish(text_id, length, expected)
        self._send(to, "/breather/text/ok", request_id, text_id, len(held.data), expected.lower())

    def _text_forget(self, to: tuple[str, int], request_id: int, args: tuple[Any, ...]) -> None:
        (text_id,) = _arguments(args, "s", "textId")
        held = self.store.forget(text_id)
        self._send(to, "/breather/text/forgotten", request_id, text_id, 1 if held else 0)

    def _group(self, to: tuple[str, int], request_id: int, args: tuple[Any, ...]) -> None:
        (text_id, offset, length_utterance, urgency_limit, markers, lang, rate, volume, voice) = _arguments(
            args, "siffssffs",
            "textId offset lengthUtterance urgencyLimit markers lang rate volume voice")
        try:
            check_budget(length_utterance, urgency_limit)
            marker_list = parse_markers(markers or None)
            check_language(lang or "en")
            settings = VoiceSettings(rate, volume, voice)
            settings.check()
        except ValueError as error:
            raise RequestError("bad-request", str(error)) from None
        if length_utterance > MAX_SYLLABLES:
            raise RequestError("bad-request", f"lengthUtterance {length_utterance:g} is over {MAX_SYLLABLES}")
        held = self.store.get(text_id)  # in order: a text ended before this request is here
        self.pool.submit(self._guarded_group, to, request_id, text_id, held, offset,
                         length_utterance, urgency_limit, marker_list, lang or "en", settings)

    def _guarded_group(self, to: tuple[str, int], request_id: int, text_id: str, *rest: Any) -> None:
        try:
            self._answer_group(to, request_id, text_id, *rest)
        except TextError as error:
            self._error(to, request_id, error.code, f"/breather/group: {error}")
        except Exception as error:  # noqa: BLE001
            log.exception("/breather/group failed")
            self._error(to, request_id, "internal", f"/breather/group: {error}")

    def _answer_group(self, to, request_id, text_id, held, offset, length_utterance, urgency_limit,
                      markers, lang, settings) -> None:
        group, start, end = held.group_at(offset, length_utterance, urgency_limit, markers, lang)
        rendered = self.renderer.render(group.spoken, group.syllables, settings)
        self._send(to, "/breather/group/reply", request_id, text_id, rendered.status, start, end,
                   group.syllables, group.brk, group.spoken, rendered.path, float(rendered.duration),
                   float(rendered.speech_start), float(rendered.speech_end), rendered.message)

    # --- life ----------------------------------------------------------------------------
    def serve_forever(self) -> None:
        try:
            self.server.serve_forever(poll_interval=0.2)
        finally:
            self.pool.shutdown(wait=False, cancel_futures=True)
            self.server.server_close()
            self.renderer.pool.close()

    def stop(self) -> None:
        if not self._stopping.is_set():
            self._stopping.set()
            threading.Thread(target=self.server.shutdown, daemon=True).start()

    def stop_on_signals(self) -> None:
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, lambda *_: self.stop())

    def stop_when_parent_exits(self, parent_pid: int) -> None:
        """Exit when the process that started us (sclang) is gone."""
        def watch() -> None:
            while not self._stopping.wait(0.5):
                if not _alive(parent_pid):
                    log.warning("parent process %d is gone: stopping", parent_pid)
                    self.stop()
                    return
        threading.Thread(target=watch, daemon=True, name="breather-parent-watch").start()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
