"""Spoken text to a measured WAV file: the cache first, then TTS, then the measurement.

``SpeechRenderer.render`` always answers. When TTS fails (espeak-ng missing, an unknown
voice, an engine that hangs past its limit) the answer has no file, a duration estimated
from the syllables and the rate, and a message that says what went wrong, so that the
character can still breathe in time.

Loudness is not rendered: files are made at the TTS volume asked for (1.0 by default),
and SuperCollider applies ``speakingLoudness`` as gain at playback, so a change of loudness
needs no new render and reuses the cache.

A render's mouth track (``mouth``: visemes and jaw from the phones its engine gave) is written
beside its WAV in the cache, under the same key (``KEY.mouth.wav``), and handed out with it
(``Rendered.mouth``); an engine that gives no phones (a stand-in engine, a Piper voice whose graph
has no durations) gives no mouth: ``mouth`` is "". A render's phones are kept in ``Rendered``
when it was rendered now (a cache hit has its mouth track, not its phones).

A render asked for on behalf of a text is pinned to it in the cache (``pin``), so that the
file stays while the text is in use.

A render's cache key (``key``) names what shapes its sound. An espeak-ng voice's key is what
it was before Piper came (the engine named as ``tts.ESPEAK_ENGINE`` when the pool runs the
default ``VoiceEngines``), so cached espeak-ng renders keep their names, and they stay shared
between characters: espeak-ng has no seed. A Piper voice's key adds the seed (its noise is
drawn from it), Piper's version and the voice files' identity (path, sizes, times). Both name
``RENDER_FORMAT``, what a render is made of: a render cached before it had a mouth track is
rendered anew.
"""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass, field
from pathlib import Path

from breather import __version__
from breather.protocol import Status
from breather.sidecar import piper_voices
from breather.sidecar.cache import RenderCache, mouth_path, render_key
from breather.sidecar.measure import Measurement, measure
from breather.sidecar.tts import (
    COMPOSITE_ENGINES,
    ESPEAK_ENGINE,
    Phones,
    TTSError,
    TTSPool,
    VoiceSettings,
    engine_version,
    estimate_duration,
)

# What a render is: 2, a WAV and its mouth track (1, before: a WAV). In every cache key.
RENDER_FORMAT = 2


@dataclass(frozen=True)
class Rendered:
    """The answer for one utterance; ``path`` is "" when nothing was rendered, ``mouth`` when it
    has no mouth track; ``phones`` are the engine's when it was rendered now, else None."""

    status: Status
    path: str
    duration: float
    speech_start: float
    speech_end: float
    message: str = ""
    mouth: str = ""
    phones: Phones | None = field(default=None, compare=False)

    @classmethod
    def measured(cls, path: str, m: Measurement, phones: Phones | None = None) -> Rendered:
        found = mouth_path(Path(path))
        return cls(Status.OK, path, m.duration, m.speech_start, m.speech_end,
                   mouth=str(found) if found.is_file() else "", phones=phones)


class SpeechRenderer:
    """Renders through a TTS pool into a cache; ``close`` stops the pool's processes."""

    def __init__(self, cache: RenderCache, pool: TTSPool):
        self.cache = cache
        self.pool = pool
        # The composite speaks espeak-ng voices as ESPEAK_ENGINE did: their keys stay.
        composite = pool.engine_spec in COMPOSITE_ENGINES
        spec = ESPEAK_ENGINE if composite else pool.engine_spec
        self.engine = f"{spec}; {engine_version()}; breather {__version__}"
        self._piper_spec = "piper" if composite else pool.engine_spec
        self._piper_engine: str | None = None

    @property
    def start_error(self) -> str | None:
        """Why the TTS engine could not start, if it could not (every render is then an estimate)."""
        return self.pool.start_error

    def close(self) -> None:
        self.pool.close()

    def key(self, spoken: str, settings: VoiceSettings) -> str:
        """The cache key of a render (see the module's words)."""
        if not piper_voices.is_piper_voice(settings.voice):
            return render_key(text=spoken, rate=settings.rate, volume=settings.volume,
                              voice=settings.voice, engine=self.engine, format=RENDER_FORMAT)
        if self._piper_engine is None:
            self._piper_engine = f"{self._piper_spec}; {piper_voices.engine_version()}; breather {__version__}"
        return render_key(text=spoken, rate=settings.rate, volume=settings.volume, voice=settings.voice,
                          engine=self._piper_engine, seed=settings.seed,
                          files=piper_voices.voice_identity(settings.voice), format=RENDER_FORMAT)

    def phones(self, spoken: str, settings: VoiceSettings) -> Phones | None:
        """The phones of a render, rendered anew outside the cache (the cache keeps the mouth
        track, not the phones): for what lists them (``breather measure``)."""
        temp = self.cache.temp_path_for(self.key(spoken, settings))
        try:
            return self.pool.render(spoken, str(temp), settings)
        finally:
            with contextlib.suppress(OSError):
                os.remove(temp)

    def render(self, spoken: str, syllables: int, settings: VoiceSettings, pin: str | None = None) -> Rendered:
        if not spoken.strip():
            return Rendered(Status.EMPTY, "", 0.0, 0.0, 0.0)
        key = self.key(spoken, settings)
        with self.cache.lock(key):
            path = self.cache.lookup(key, pin)
            if path is not None:
                with contextlib.suppress(RuntimeError, OSError):
                    return Rendered.measured(str(path), measure(path))
            temp = self.cache.temp_path_for(key)
            mouth_temp = self.cache.mouth_temp_path_for(key)
            try:
                phones, measured = self.pool.speak(spoken, str(temp), settings)
                m = measured or measure(temp)
                if phones is not None:
                    # Here, not at the top: numpy is not loaded until a render needs it (test_takes).
                    from breather.sidecar import mouth

                    mouth.write(mouth_temp, mouth.track(phones, m.duration))
                path = self.cache.commit(key, temp, pin, mouth_temp if phones is not None else None)
            except (TTSError, RuntimeError, OSError) as error:
                for left in (temp, mouth_temp):
                    with contextlib.suppress(OSError):
                        os.remove(left)
                estimate = estimate_duration(syllables, settings.rate)
                return Rendered(Status.ESTIMATED, "", estimate, 0.0, estimate, str(error))
        return Rendered.measured(str(path), m, phones)
