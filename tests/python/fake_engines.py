"""Stand-in TTS engines for tests of the isolation around the real one (unit tests only).

``ScriptedEngine`` writes a short tone for any text, hangs on a text that contains
"HANG", and raises on one that contains "FAIL". ``BrokenEngine`` cannot start.
``PlainEspeakEngine`` is the real espeak-ng started as before it gave phonemes.
"""

import time

import numpy as np
import soundfile

from breather.sidecar.tts import SAMPLE_RATE, Voice


class ScriptedEngine:
    def voices(self):
        return [Voice("fake/one", "Fake One", ("xx", "xx-yy")), Voice("fake/two", "Fake Two", ("zz",))]

    def render(self, text, path, rate, volume, voice):
        if "HANG" in text:
            time.sleep(3600)
        if "FAIL" in text:
            raise RuntimeError("scripted failure")
        tone = 0.5 * np.sin(np.arange(int(0.01 * len(text) * SAMPLE_RATE)) * 0.1)
        data = np.concatenate([np.zeros(1000), tone, np.zeros(2000)])
        soundfile.write(path, data, SAMPLE_RATE, subtype="PCM_16", format="WAV")


class BrokenEngine:
    def __init__(self):
        raise OSError("libespeak-ng.so.1: cannot open shared object file")


class SlowEngine(ScriptedEngine):
    """Takes 1.2 s for every render, as a slow TTS would: the character must hold its breath."""

    def render(self, text, path, rate, volume, voice):
        time.sleep(1.2)
        tone = 0.5 * np.sin(np.arange(int(0.06 * len(text) * SAMPLE_RATE)) * 0.1)
        data = np.concatenate([np.zeros(500), tone, np.zeros(500)])
        soundfile.write(path, data, SAMPLE_RATE, subtype="PCM_16", format="WAV")


class PlainEspeakEngine:
    """espeak-ng started by pyttsx3 itself, without phoneme events, as before Breather asked for
    them (``Pyttsx3Engine`` then gives no phones): the sound to compare with, byte for byte."""

    def __init__(self):
        import pyttsx3

        from breather.sidecar.tts import Pyttsx3Engine

        self._driver = pyttsx3.init("espeak")
        self._engine = Pyttsx3Engine()

    def voices(self):
        return self._engine.voices()

    def render(self, text, path, rate, volume, voice):
        return self._engine.render(text, path, rate, volume, voice)
