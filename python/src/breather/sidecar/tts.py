"""Text to speech in worker processes: pyttsx3 on espeak-ng, isolated and time-limited.

pyttsx3's engine is not thread-safe and its ``runAndWait`` can block, so each engine
lives in a process of its own (``TTSWorker``), and a small pool of them serves renders
(``TTSPool``). A render that does not finish within its time limit, or a worker that dies,
costs only that worker: it is killed and replaced, and the caller gets a ``TTSError``. A
stuck render never blocks the other requests.

An engine is any class with ``voices() -> list[Voice]`` and
``render(text, path, rate, volume, voice[, seed])``; one whose ``render`` takes ``seed`` gets
the character's variation seed (an engine whose sound has noise draws it from the seed), and
one with ``resolve_voice(requested) -> str`` resolves (and may load) its voices itself.
``render`` returns the utterance's phones, ``[(start, end, phoneme), ...]`` in seconds from the
start of the file it wrote, the phoneme in IPA ("" or punctuation for a pause), in order and
never overlapping (``Phones``), or None when it cannot say them: the worker sends them back with
its "ok" and ``TTSPool.render`` returns them; with None the group has no mouth track
(``speech.Rendered.mouth`` is ""). The
engine workers run by default is ``engines.VoiceEngines``: espeak-ng (``Pyttsx3Engine``) and
Piper (``piper_engine``), chosen by the voice id. ``--tts-engine module:Class`` picks another
(tests use it to make an engine hang).

A voice may be asked for by its engine id (``sit/cmn``), by the last part of the id
(``cmn``) or by a language code (``zh``); ``resolve_voice`` finds the id, in that order, and
an unknown voice is refused with the close matches named. An id that starts with ``piper:``
names a Piper voice (``piper_voices``), never found by a language.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import difflib
import importlib
import inspect
import multiprocessing
import multiprocessing.connection
import os
import queue
import threading
import time
import wave
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

from breather.protocol import DEFAULT_RATE, SECONDS_PER_SYLLABLE
from breather.sidecar.measure import Measurement, measure_wav

# espeak-ng alone; what DEFAULT_ENGINE was before Piper (its renders' cache keys still name it).
ESPEAK_ENGINE = "breather.sidecar.tts:Pyttsx3Engine"
# espeak-ng and Piper, by voice id, loading a Piper voice at its first use
# (engines.LazyVoiceEngines): the default voice is espeak-ng's (protocol.voice_for), and a model
# is some 200 MB and 2.5 s of a core a worker.
DEFAULT_ENGINE = "breather.sidecar.engines:LazyVoiceEngines"
# For what only lists or checks voices: loads nothing either.
LISTING_ENGINE = DEFAULT_ENGINE
# The same, loading the shipped Piper voice as a worker starts (engines.VoiceEngines), so that
# the first `say` with it never waits the model's load: give it to `breather serve --tts-engine`
# (in sclang, through BreatherSidecar.extraArgs).
PRELOADING_ENGINE = "breather.sidecar.engines:VoiceEngines"
COMPOSITE_ENGINES = (DEFAULT_ENGINE, PRELOADING_ENGINE)
# espeak-ng speaks at 22,050 Hz, as pyttsx3 assumes; every WAV it writes has this rate (a Piper
# voice writes its own rate: 22,050 Hz for the shipped one; readers take the rate from the file).
SAMPLE_RATE = 22050
# Its samples are 16-bit (mono): two bytes each.
SAMPLE_BYTES = 2
RATE_RANGE = (80.0, 450.0)  # what espeak-ng accepts
MAX_SEED = 2**31 - 1  # protocol.MAX_SEED: a character's variation seed is 0..MAX_SEED
PIPER_PREFIX = "piper:"  # piper_voices.PREFIX
MAX_PIPER_ID = 1000  # piper_voices.MAX_ID_LENGTH: a path to a voice file may be long
DEFAULT_TIMEOUT = 5.0
RESTART_BACKOFF = 5.0  # seconds between tries to start an engine that failed to start
_CONTEXT = multiprocessing.get_context("spawn")

# What an engine's render gives back: (start s, end s, IPA phoneme), from the start of its file.
Phone = tuple[float, float, str]
Phones = list[Phone]


class Spoken(NamedTuple):
    """What a worker gives back for a render: the engine's phones (None if it gave none) and the
    measurement of the file, taken in the worker that wrote it (``measure.measure_wav``), so that
    the sidecar's own process need not read the file again; None when only ``measure`` reads it."""

    phones: Phones | None
    measurement: Measurement | None


class TTSError(Exception):
    """A render failed; the message says why in words a user can act on."""


class TTSRequestError(TTSError):
    """The engine is well but refused this request (an unknown voice, text it cannot say)."""


@dataclass(frozen=True)
class Voice:
    """One voice of an engine: its id (what the engine is given), a name, its languages, and
    the engine's name ("espeak-ng", "piper"; "" when an engine does not say)."""

    id: str
    name: str
    languages: tuple[str, ...] = ()
    engine: str = ""


def resolve_voice(requested: str, voices: list[Voice]) -> str:
    """The id of the voice meant by ``requested``: "" (the engine's default) stays "".

    Tried in order, ignoring case: an exact id; an id whose last path part it is ("cmn" for
    "sit/cmn"); a voice of that language, one whose first language it is before one that
    also speaks it ("pt" is "roa/pt", not "roa/pt-br"). Raises TTSRequestError otherwise.
    A ``piper:`` id is looked for as a Piper voice's files (``piper_voices.resolve``) unless
    it is one of ``voices``; its case is kept (it may be a path).
    """
    if not requested:
        return ""
    if requested.startswith(PIPER_PREFIX):
        if any(v.id == requested for v in voices):
            return requested
        from breather.sidecar import piper_voices

        return piper_voices.resolve(requested)
    wanted = requested.lower()
    for matches in (
        [v for v in voices if v.id.lower() == wanted],
        [v for v in voices if v.id.lower().rsplit("/", 1)[-1] == wanted],
        [v for v in voices if v.languages and v.languages[0].lower() == wanted],
        [v for v in voices if wanted in (lang.lower() for lang in v.languages)],
    ):
        if matches:
            return matches[0].id
    names = {v.id.lower() for v in voices} | {v.id.lower().rsplit("/", 1)[-1] for v in voices}
    names |= {lang.lower() for v in voices for lang in v.languages}
    close = difflib.get_close_matches(wanted, sorted(names), n=5, cutoff=0.6)
    hint = f"; close: {', '.join(close)}" if close else ""
    raise TTSRequestError(f"unknown voice {requested!r}{hint} (`breather voices` lists them)")


@dataclass(frozen=True)
class VoiceSettings:
    rate: float = float(DEFAULT_RATE)  # words per minute
    volume: float = 1.0  # 0..1, the TTS engine's own volume
    voice: str = ""  # an engine voice id; "" for the engine's default
    seed: int = 0  # the character's variation seed, 0..MAX_SEED: a Piper voice's noise is drawn from it

    def check(self) -> None:
        if not RATE_RANGE[0] <= self.rate <= RATE_RANGE[1]:
            raise ValueError(f"rate {self.rate} is outside {RATE_RANGE[0]:g}..{RATE_RANGE[1]:g} words per minute")
        if not 0.0 <= self.volume <= 1.0:
            raise ValueError(f"volume {self.volume} is outside 0..1")
        if not 0 <= self.seed <= MAX_SEED:
            raise ValueError(f"seed {self.seed} is outside 0..{MAX_SEED}")
        if self.voice.startswith(PIPER_PREFIX):
            # A name or an absolute path: printable, on one line (a path may hold spaces).
            if len(self.voice) > MAX_PIPER_ID or not self.voice.isprintable():
                raise ValueError(f"voice {self.voice[:100]!r} is not a voice id")
        elif len(self.voice) > 100 or any(not (c.isalnum() or c in "-_/+.") for c in self.voice):
            raise ValueError(f"voice {self.voice[:100]!r} is not a voice id")


def estimate_duration(syllables: int, rate: float = DEFAULT_RATE) -> float:
    """Seconds of speech for a number of syllables at a rate, when nothing was measured."""
    return syllables * SECONDS_PER_SYLLABLE * DEFAULT_RATE / rate


class _EspeakVoice(ctypes.Structure):
    """espeak_VOICE of espeak-ng's speak_lib.h. ``languages`` is read as raw memory: it holds
    several entries, each a priority byte and a NUL-terminated code, ended by a zero byte
    (pyttsx3's voice list gives only the first)."""

    _fields_ = [("name", ctypes.c_char_p), ("languages", ctypes.c_void_p), ("identifier", ctypes.c_char_p),
                ("gender", ctypes.c_ubyte), ("age", ctypes.c_ubyte), ("variant", ctypes.c_ubyte),
                ("xx1", ctypes.c_ubyte), ("score", ctypes.c_int), ("spare", ctypes.c_void_p)]


class _EspeakEventId(ctypes.Union):
    """The ``id`` union of espeak_EVENT: a phoneme event's name is ``string`` (up to 8 bytes of UTF-8)."""

    _fields_ = [("number", ctypes.c_int), ("name", ctypes.c_char_p), ("string", ctypes.c_char * 8)]


class _EspeakEvent(ctypes.Structure):
    """espeak_EVENT of speak_lib.h. ``sample`` is the event's position in samples from the start of
    the message's sound (``audio_position`` is the same in whole milliseconds)."""

    _fields_ = [("type", ctypes.c_int), ("unique_identifier", ctypes.c_uint), ("text_position", ctypes.c_int),
                ("length", ctypes.c_int), ("audio_position", ctypes.c_int), ("sample", ctypes.c_int),
                ("user_data", ctypes.c_void_p), ("id", _EspeakEventId)]


_SynthCallback = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_short), ctypes.c_int,
                                  ctypes.POINTER(_EspeakEvent))


class _EspeakNG:
    """The few calls of espeak-ng's public C API (speak_lib.h) that a render makes, on the
    library pyttsx3 loaded (one library in the process: the same state)."""

    EVENT_LIST_TERMINATED, EVENT_WORD, EVENT_MSG_TERMINATED, EVENT_PHONEME = 0, 1, 6, 7  # espeak_EVENT_TYPE
    AUDIO_OUTPUT_RETRIEVAL = 1
    # pyttsx3's espeak driver starts espeak-ng in retrieval mode with buffers of 1000 ms and no
    # options (pyttsx3/drivers/espeak.py); Breather starts it so, with phoneme events, in IPA.
    BUFFER_MS = 1000
    INITIALIZE_PHONEME_EVENTS, INITIALIZE_PHONEME_IPA = 0x0001, 0x0002
    RATE, VOLUME = 1, 2  # espeak_PARAMETER
    POS_CHARACTER = 1
    CHARS_UTF8 = 1
    ENDPAUSE = 0x1000

    def __init__(self) -> None:
        try:
            library = ctypes.CDLL("libespeak-ng.so.1")  # the name pyttsx3 loads on Linux
        except OSError:
            library = ctypes.CDLL(ctypes.util.find_library("espeak-ng") or "libespeak-ng.so.1")
        self.library = library
        self._set_callback = library.espeak_SetSynthCallback
        self._set_callback.argtypes, self._set_callback.restype = [_SynthCallback], None
        self._synth = library.espeak_Synth
        self._synth.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_uint, ctypes.c_int, ctypes.c_uint,
                                ctypes.c_uint, ctypes.POINTER(ctypes.c_uint), ctypes.c_void_p]
        self._synth.restype = ctypes.c_int
        self._set_voice = library.espeak_SetVoiceByName
        self._set_voice.argtypes, self._set_voice.restype = [ctypes.c_char_p], ctypes.c_int
        self._set_parameter = library.espeak_SetParameter
        self._set_parameter.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int]
        self._set_parameter.restype = ctypes.c_int
        self._initialize = library.espeak_Initialize
        self._initialize.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_char_p, ctypes.c_int]
        self._initialize.restype = ctypes.c_int
        self._callback: Any = None  # the C function pointer must outlive every call of it

    def initialize(self) -> int:
        """Start espeak-ng as pyttsx3 would, with IPA phoneme events; its sample rate, or -1."""
        return int(self._initialize(self.AUDIO_OUTPUT_RETRIEVAL, self.BUFFER_MS, None,
                                    self.INITIALIZE_PHONEME_EVENTS | self.INITIALIZE_PHONEME_IPA))

    def default_voice(self) -> str:
        """The name of espeak-ng's current voice, as pyttsx3's driver reads it after its start."""
        get = self.library.espeak_GetCurrentVoice
        get.argtypes, get.restype = [], ctypes.POINTER(_EspeakVoice)
        current = get()
        return current.contents.name.decode("utf-8") if current and current.contents.name else ""

    def set_callback(self, callback: Callable[[Any, int, Any], int]) -> None:
        self._callback = _SynthCallback(callback)
        self._set_callback(self._callback)

    def set_voice(self, voice: str) -> None:
        if self._set_voice(voice.encode("utf-8")) != 0:
            raise TTSError(f"espeak-ng has no voice {voice!r}")

    def set_parameter(self, parameter: int, value: int) -> None:
        self._set_parameter(parameter, value, 0)

    def synth(self, text: str) -> int:
        data = text.encode("utf-8")
        # The buffer size is a hint to espeak-ng; pyttsx3 passes ten bytes a byte, and so do we.
        return int(self._synth(data, len(data) * 10, 0, self.POS_CHARACTER, 0, self.ENDPAUSE | self.CHARS_UTF8,
                               None, None))

    def voices(self) -> list[Voice]:
        """Every voice espeak-ng lists, with all its languages; ids lower-case, as pyttsx3 gives them."""
        prototype = ctypes.CFUNCTYPE(ctypes.POINTER(ctypes.POINTER(_EspeakVoice)), ctypes.c_void_p)
        listed = prototype(("espeak_ListVoices", self.library))(None)
        voices = []
        i = 0
        while listed[i]:
            entry = listed[i].contents
            languages = []
            address = entry.languages
            while address and ctypes.string_at(address, 1) != b"\0":
                code = ctypes.string_at(address + 1)  # up to its NUL
                languages.append(code.decode("utf-8", "replace"))
                address += 2 + len(code)
            identifier = (entry.identifier or b"").decode("utf-8", "replace").lower()
            name = " ".join((entry.name or b"").decode("utf-8", "replace").split())  # "Cherokee " has a space
            voices.append(Voice(identifier, name, tuple(languages)))
            i += 1
        return voices


class Pyttsx3Engine:
    """espeak-ng, started by pyttsx3, writing 16-bit mono WAV files.

    pyttsx3's public ``Engine`` starts espeak-ng (in its retrieval mode, at 22,050 Hz) and
    names its default voice; the voice, rate and volume are set and the samples collected
    through espeak-ng's own public C API (``_EspeakNG``), synchronously, in this order: set,
    then synthesise. pyttsx3's way to a file, ``save_to_file`` and ``runAndWait``, is not used:
    in pyttsx3 2.99 ``runAndWait`` ends with a ``stop`` that cancels espeak-ng whenever its
    last utterance has not quite ended, and with it the rate and volume changes queued behind
    it, so a group is now and then spoken at the last group's rate (measured: a run of
    seventeen groups, three of them otherwise); it also writes the file before it adds the
    last buffer, and prints a line on stdout for each file.

    **Phones.** espeak-ng says when each phoneme starts (its phoneme events, to the sample) only
    if it was started with them asked for, and it can be started only once in a process (a
    second ``espeak_Initialize`` starts a second synthesis thread on the first one's mutexes).
    So the first engine of a process starts espeak-ng itself, just as pyttsx3's driver would (the
    same output mode and buffer length, plus the phoneme options) and tells the driver that it
    has been started (``_start_espeak``). A phoneme's end is the next one's start; espeak-ng's
    pauses come as phonemes named "" (a vowel after a liquid or a nasal has its event a little
    after its start: espeak-ng's choice). The sound is the same, byte for byte, as without the
    events (test_mouth.py compares the two). Should pyttsx3 have started espeak-ng first in this
    process, ``render`` returns None: no phones, the same sound.
    """

    def __init__(self) -> None:
        import pyttsx3

        self._espeak = _EspeakNG()
        self._phones_known = _start_espeak(self._espeak)
        self._engine = pyttsx3.init("espeak")  # held: its end would unset espeak-ng's callback
        self._default_voice = str(self._engine.getProperty("voice"))
        self._voices = self._espeak.voices()
        self._chunks: list[bytes] = []
        self._marks: list[tuple[int, str]] = []  # (sample, IPA) of each phoneme event
        self._done = threading.Event()
        self._espeak.set_callback(self._collect)

    def _collect(self, wav: Any, count: int, events: Any) -> int:
        """espeak-ng's callback, on its own thread: keep the samples and phonemes, note the end."""
        if count > 0:
            self._chunks.append(ctypes.string_at(wav, count * SAMPLE_BYTES))
        i = 0
        while events[i].type != _EspeakNG.EVENT_LIST_TERMINATED:
            event = events[i]
            if event.type == _EspeakNG.EVENT_PHONEME:
                self._marks.append((int(event.sample), event.id.string.decode("utf-8", "replace")))
            elif event.type == _EspeakNG.EVENT_MSG_TERMINATED:
                self._done.set()
            i += 1
        return 0

    def voices(self) -> list[Voice]:
        return list(self._voices)

    def render(self, text: str, path: str, rate: float, volume: float, voice: str) -> Phones | None:
        self._espeak.set_voice(voice or self._default_voice)
        self._espeak.set_parameter(_EspeakNG.RATE, int(round(rate)))
        self._espeak.set_parameter(_EspeakNG.VOLUME, int(round(volume * 100, 2)))  # as pyttsx3 sets it
        self._chunks = []
        self._marks = []
        self._done.clear()
        if self._espeak.synth(text) != 0:
            raise TTSError("espeak-ng refused the text")
        # The end-of-message event comes with the last buffer. (espeak_Synchronize would do
        # too, but it polls every 20 ms, which is most of a render's time.)
        if not self._done.wait(60):
            raise TTSError("espeak-ng did not finish the text")
        # The standard library's wave writes the bytes that soundfile would, and loads no numpy
        # into the worker (about 15 MiB of a render's memory).
        with wave.open(path, "wb") as out:
            out.setnchannels(1)
            out.setsampwidth(SAMPLE_BYTES)
            out.setframerate(SAMPLE_RATE)
            out.writeframes(b"".join(self._chunks))
        if not self._phones_known:
            return None
        return espeak_phones(self._marks, sum(len(c) for c in self._chunks) // SAMPLE_BYTES)


_espeak_started_here = False  # whether this process's espeak-ng was started by _start_espeak


def _start_espeak(espeak: _EspeakNG) -> bool:
    """Start espeak-ng with phoneme events before pyttsx3 does (see ``Pyttsx3Engine``); whether
    its phoneme events are on (False when pyttsx3 started it first, without them)."""
    global _espeak_started_here
    from pyttsx3.drivers import espeak as driver

    if _espeak_started_here:
        return True
    if driver.EspeakDriver._moduleInitialized:
        return False
    if espeak.initialize() == -1:
        raise RuntimeError("could not initialize espeak")  # pyttsx3's own words
    # What pyttsx3's driver does after its own espeak_Initialize.
    driver.EspeakDriver._defaultVoice = espeak.default_voice() or "gmw/en"
    driver.EspeakDriver._moduleInitialized = True
    _espeak_started_here = True
    return True


def espeak_phones(marks: list[tuple[int, str]], samples: int) -> Phones:
    """Phones from espeak-ng's phoneme events (sample, IPA): each ends where the next starts,
    the last at the end of the sound; events at one sample (none of sound) are dropped."""
    phones: Phones = []
    bounded = [*marks, (samples, "")]
    for (start, name), (end, _) in zip(bounded, bounded[1:], strict=False):
        end = min(end, samples)
        if end > start:
            phones.append((start / SAMPLE_RATE, end / SAMPLE_RATE, name))
    return phones


def engine_version() -> str:
    """Names the engine's version, for cache keys: a new espeak-ng renders anew."""
    import subprocess
    from importlib.metadata import PackageNotFoundError, version

    try:
        pyttsx3_version = version("pyttsx3")
    except PackageNotFoundError:
        pyttsx3_version = "?"
    try:
        espeak = subprocess.run(["espeak-ng", "--version"], capture_output=True, text=True, timeout=5).stdout
        espeak = espeak.split("Data at")[0].strip()
    except (OSError, subprocess.SubprocessError):
        espeak = "espeak-ng ?"
    return f"pyttsx3 {pyttsx3_version}; {espeak}"


def load_engine_class(spec: str) -> type:
    """The class named by "module:Class"; only a name to import, never code to run."""
    module_name, _, class_name = spec.partition(":")
    if not module_name or not class_name.isidentifier():
        raise ValueError(f"engine {spec!r} is not of the form module:Class")
    found = getattr(importlib.import_module(module_name), class_name)
    if not isinstance(found, type):
        raise ValueError(f"engine {spec!r} is not a class")
    return found


def _takes_seed(render: Callable[..., Any]) -> bool:
    """Whether an engine's ``render`` takes the ``seed`` (engines made before it do not)."""
    try:
        return "seed" in inspect.signature(render).parameters
    except (TypeError, ValueError):
        return False


# A TTS worker runs below the audio server's priority: a neural voice takes a core while it
# speaks, and the server's and sclang's frames must never wait for it.
WORKER_NICENESS = 10


def _worker_main(conn: multiprocessing.connection.Connection, engine_spec: str) -> None:
    with contextlib.suppress(OSError):
        os.nice(WORKER_NICENESS)
    try:
        engine = load_engine_class(engine_spec)()
        voices: list[Voice] = list(engine.voices())
    except Exception as error:  # noqa: BLE001 - any failure to start is reported as such
        conn.send(("failed", f"the TTS engine did not start: {error}"))
        return
    conn.send(("ready", voices))
    own_resolve = getattr(engine, "resolve_voice", None)
    seeded = _takes_seed(engine.render)
    while True:
        try:
            job = conn.recv()
        except EOFError:
            return
        text, path, rate, volume, voice, seed = job
        try:
            voice = own_resolve(voice) if own_resolve is not None else resolve_voice(voice, voices)
        except TTSRequestError as error:
            conn.send(("error", str(error)))
            continue
        except Exception as error:  # noqa: BLE001 - an engine's own resolution failed: the request is refused
            conn.send(("error", f"TTS failed: {error}"))
            continue
        try:
            if seeded:
                phones = engine.render(text, path, rate, volume, voice, seed=seed)
            else:
                phones = engine.render(text, path, rate, volume, voice)
            conn.send(("ok", Spoken(_checked_phones(phones), measure_wav(path))))
        except Exception as error:  # noqa: BLE001
            conn.send(("error", f"TTS failed: {error}"))


def _checked_phones(phones: Any) -> Phones | None:
    """An engine's phones as plain tuples (they cross a pipe), or None if it gave none."""
    if phones is None:
        return None
    return [(float(start), float(end), str(name)) for start, end, name in phones]


class TTSWorker:
    """One engine in one process; ``render`` waits at most ``timeout`` seconds."""

    def __init__(self, engine_spec: str = DEFAULT_ENGINE, start_timeout: float = 20.0):
        self.engine_spec = engine_spec
        parent, child = _CONTEXT.Pipe()
        self._conn = parent
        self._process = _CONTEXT.Process(target=_worker_main, args=(child, engine_spec), daemon=True)
        self._process.start()
        child.close()
        self.voices: list[Voice] = []
        if not parent.poll(start_timeout):
            self.close()
            raise TTSError(f"the TTS engine did not start within {start_timeout:g} s")
        try:
            status, payload = parent.recv()
        except EOFError:
            self.close()
            raise TTSError("the TTS engine's process died while starting") from None
        if status != "ready":
            self.close()
            raise TTSError(str(payload))
        self.voices = payload

    def render(self, text: str, path: str, settings: VoiceSettings, timeout: float) -> Phones | None:
        """Render into ``path``; the engine's phones (None if it gave none)."""
        return self.speak(text, path, settings, timeout).phones

    def speak(self, text: str, path: str, settings: VoiceSettings, timeout: float) -> Spoken:
        """Render into ``path``; the phones and the file's measurement."""
        try:
            self._conn.send((text, path, settings.rate, settings.volume, settings.voice, settings.seed))
            if not self._conn.poll(timeout):
                raise TTSError(f"the TTS engine did not answer within {timeout:g} s")
            status, message = self._conn.recv()
        except (EOFError, OSError, BrokenPipeError):
            raise TTSError("the TTS engine's process died") from None
        if status != "ok":
            raise TTSRequestError(message)
        phones, measurement = message
        return Spoken(_checked_phones(phones), measurement if isinstance(measurement, Measurement) else None)

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self._conn.close()
        if self._process.is_alive():
            self._process.kill()
        self._process.join(timeout=5)


class TTSPool:
    """A few workers; a worker that fails or hangs is replaced by a new one. ``start=False``:
    none until ``start`` (a render waits for one meanwhile, up to its time limit)."""

    def __init__(self, size: int = 2, engine_spec: str = DEFAULT_ENGINE, timeout: float = DEFAULT_TIMEOUT,
                 start: bool = True):
        self.size = size
        self.engine_spec = engine_spec
        self.timeout = timeout
        self._idle: queue.Queue[TTSWorker | None] = queue.Queue()
        self._closed = False
        self._restart_guard = threading.Lock()
        self._last_failed_start = 0.0
        self.start_error: str | None = None
        self.voices: list[Voice] = []
        if start:
            self.start()

    def start(self) -> None:
        """Start the workers, all at once, and wait until each has started or failed."""
        starters = [threading.Thread(target=self._add_worker, daemon=True) for _ in range(self.size)]
        for t in starters:
            t.start()
        for t in starters:
            t.join()

    def _add_worker(self) -> None:
        try:
            worker = TTSWorker(self.engine_spec)
        except TTSError as error:
            self.start_error = str(error)
            with self._restart_guard:
                self._last_failed_start = time.monotonic()
            self._idle.put(None)  # a slot that answers with the start error
            return
        self.voices = worker.voices
        self._idle.put(worker)

    def _replace_slot(self) -> None:
        """Start a worker for a slot in the background; after a failed start, wait a while."""
        with self._restart_guard:
            if time.monotonic() - self._last_failed_start < RESTART_BACKOFF:
                self._idle.put(None)
                return
        threading.Thread(target=self._add_worker, daemon=True).start()

    def render(self, text: str, path: str, settings: VoiceSettings) -> Phones | None:
        """Render into ``path``; the phones the engine gave (None if it gave none)."""
        return self.speak(text, path, settings).phones

    def speak(self, text: str, path: str, settings: VoiceSettings) -> Spoken:
        """Render into ``path``; the phones and the file's measurement (``Spoken``)."""
        if self._closed:
            raise TTSError("the TTS pool is closed")
        try:
            worker = self._idle.get(timeout=self.timeout)
        except queue.Empty:
            raise TTSError(f"no TTS engine was free within {self.timeout:g} s") from None
        if worker is None:
            # The slot's engine could not start: try again, in the background, for later.
            self._replace_slot()
            raise TTSError(self.start_error or "the TTS engine is not available")
        try:
            spoken = worker.speak(text, path, settings, self.timeout)
        except TTSRequestError:
            self._idle.put(worker)  # the engine is fine; the request was not
            raise
        except TTSError:
            worker.close()  # hung or dead: replace it, in the background
            self._replace_slot()
            raise
        self._idle.put(worker)
        return spoken

    def close(self) -> None:
        self._closed = True
        while True:
            try:
                worker = self._idle.get_nowait()
            except queue.Empty:
                return
            if worker is not None:
                worker.close()

