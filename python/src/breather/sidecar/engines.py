"""The engine the TTS workers run: espeak-ng and Piper in one, chosen by the voice id.

A voice id that starts with ``piper:`` goes to Piper (``piper_engine``; ``piper_voices`` says
what the ids name); any other, and "" (espeak-ng's default voice), to espeak-ng
(``Pyttsx3Engine``), resolved as before (``tts.resolve_voice``). ``voices()`` lists both
engines' voices, each with its engine named (``Voice.engine``: ``espeak-ng`` or ``piper``).

espeak-ng must start, as before (without it the engine does not start). Piper may be missing
(its packages not installed) or its voice broken: espeak-ng voices speak all the same, and a
Piper voice is refused with the reason. ``VoiceEngines`` loads the shipped Piper voice when
the worker starts, so that the first group said with it does not wait the model's load (about
2.5 s); ``LazyVoiceEngines``, the default (``tts.DEFAULT_ENGINE``: the default voice is
espeak-ng's), loads it at its first use, so that sidecars that speak espeak-ng only (a crowd's)
hold no model (some 200 MB a worker).
"""

from __future__ import annotations

import dataclasses
import logging
from typing import Any

from breather.sidecar import piper_voices
from breather.sidecar.tts import Phones, Pyttsx3Engine, TTSRequestError, Voice, resolve_voice

log = logging.getLogger("breather.engines")

ESPEAK_NAME = "espeak-ng"


class VoiceEngines:
    """espeak-ng and Piper behind one engine interface (see the module's words)."""

    preload = True

    def __init__(self) -> None:
        self.espeak = Pyttsx3Engine()
        self._espeak_voices = [dataclasses.replace(v, engine=ESPEAK_NAME) for v in self.espeak.voices()]
        self.piper: Any = None
        self.piper_error = ""
        if self.preload:
            piper = self._piper_or_none()
            try:
                if piper is not None:
                    piper.load(piper_voices.SHIPPED_ID)
            except TTSRequestError as error:
                log.warning("the shipped Piper voice did not load: %s", error)

    def voices(self) -> list[Voice]:
        # The files' list (piper_voices) needs neither onnxruntime nor a model.
        return [*self._espeak_voices, *piper_voices.list_voices()]

    def _piper_or_none(self) -> Any:
        """The Piper engine, made (and onnxruntime, onnx and piper imported: about a second and
        80 MB) at its first use; None, with ``piper_error`` saying why, when it is not installed."""
        if self.piper is None and not self.piper_error:
            try:
                from breather.sidecar.piper_engine import PiperEngine
            except ImportError as error:
                self.piper_error = f"Piper is not installed ({error}): `make setup` installs it"
            else:
                self.piper = PiperEngine()
        return self.piper

    def _piper(self) -> Any:
        if self._piper_or_none() is None:
            raise TTSRequestError(self.piper_error)
        return self.piper

    def resolve_voice(self, requested: str) -> str:
        """A Piper id, once its voice is loaded; an espeak-ng voice by ``tts.resolve_voice``."""
        if piper_voices.is_piper_voice(requested):
            return str(self._piper().resolve_voice(requested))
        return resolve_voice(requested, self._espeak_voices)

    def render(self, text: str, path: str, rate: float, volume: float, voice: str, seed: int = 0) -> Phones | None:
        """The engine's phones (tts: the engine interface)."""
        if piper_voices.is_piper_voice(voice):
            phones: Phones | None = self._piper().render(text, path, rate, volume, voice, seed)
            return phones
        return self.espeak.render(text, path, rate, volume, voice)  # its sound takes no seed


class LazyVoiceEngines(VoiceEngines):
    """``VoiceEngines`` that loads a Piper voice only when it first speaks."""

    preload = False
