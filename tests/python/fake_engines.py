"""Stand-in TTS engines for tests of the isolation around the real one (unit tests only).

``ScriptedEngine`` writes a short tone for any text, hangs on a text that contains
"HANG", and raises on one that contains "FAIL". ``BrokenEngine`` cannot start.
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
