"""How long a rendered utterance is, and where its speech really starts and ends.

TTS pads silence at both ends of a file. For sync, SuperCollider needs the first and last
voiced samples: it starts the file so that its first voiced sample lands on the start of
the expiration, and ends the expiration ramp on the last one. A sample counts as speech
when its magnitude reaches ``THRESHOLD_DB`` below full scale (-40 dBFS, 0.01): espeak-ng's
padding is digital silence, and its quietest voiced onsets are well above that.
"""

from __future__ import annotations

import math
import struct
import sys
import wave
from dataclasses import dataclass
from pathlib import Path

THRESHOLD_DB = -40.0
PCM16_SCALE = 32768  # a 16-bit sample's full scale, as soundfile reads it into floats


@dataclass(frozen=True)
class Measurement:
    """Times in seconds from the start of the file; frames are sample counts."""

    duration: float
    speech_start: float
    speech_end: float
    sample_rate: int
    frames: int
    first_voiced: int  # index of the first voiced sample
    last_voiced: int  # index of the last voiced sample


def voiced_int16(threshold_db: float = THRESHOLD_DB) -> int:
    """The least 16-bit magnitude that counts as speech: the least integer whose float32 value
    (k / 32768, exact in float32, as soundfile reads it) reaches the threshold in float32, as
    the float path compares them."""
    threshold = _float32(10 ** (threshold_db / 20))
    least = max(1, math.floor(threshold * PCM16_SCALE) - 2)  # below it, whatever the rounding
    while least / PCM16_SCALE < threshold:
        least += 1
    return least


def _float32(value: float) -> float:
    return float(struct.unpack("f", struct.pack("f", value))[0])


def measure_wav(path: str | Path, threshold_db: float = THRESHOLD_DB) -> Measurement | None:
    """``measure`` of a 16-bit PCM WAV without numpy, for a TTS worker to measure the file it has
    just written; None for any other file (``measure`` reads those). Speech rarely starts or ends
    far from a file's ends, so the samples are looked at from each end, a block at a time."""
    if sys.byteorder != "little":
        return None  # a WAV's samples are little-endian; memoryview reads them in the machine's order
    try:
        with wave.open(str(path), "rb") as f:
            if f.getsampwidth() != 2:
                return None
            channels, rate, data = f.getnchannels(), f.getframerate(), f.readframes(f.getnframes())
    except (OSError, EOFError, wave.Error):
        return None
    samples = memoryview(data).cast("h")
    frames = len(samples) // channels
    least = voiced_int16(threshold_db)
    first = _first_voiced(samples, least, range(0, len(samples), _SCAN_BLOCK))
    if first is None:
        return Measurement(frames / rate, 0.0, 0.0, rate, frames, 0, 0)
    last = _first_voiced(samples, least, range(len(samples) - 1, -1, -_SCAN_BLOCK), backwards=True)
    assert last is not None  # the forward scan found one
    first, last = first // channels, last // channels
    return Measurement(frames / rate, first / rate, (last + 1) / rate, rate, frames, first, last)


_SCAN_BLOCK = 512  # samples looked at in one go by measure_wav


def _first_voiced(samples: memoryview, least: int, starts: range, backwards: bool = False) -> int | None:
    """The index of the first voiced sample met scanning blocks from `starts` (each block's first
    sample; backwards: its last)."""
    for at in starts:
        lo, hi = (max(0, at - _SCAN_BLOCK + 1), at + 1) if backwards else (at, min(len(samples), at + _SCAN_BLOCK))
        block = samples[lo:hi]
        if max(block) >= least or min(block) <= -least:
            order = range(hi - 1, lo - 1, -1) if backwards else range(lo, hi)
            return next(i for i in order if samples[i] >= least or samples[i] <= -least)
    return None


def measure(path: str | Path, threshold_db: float = THRESHOLD_DB) -> Measurement:
    """Measure a sound file; a file with no voiced sample has start = end = 0."""
    # Imported here, not at the top: a render's sidecar holds no numpy while sclang compiles
    # its class library (cli's _warm_up loads them ahead of the first group).
    import numpy as np
    import soundfile

    with soundfile.SoundFile(str(path)) as f:
        rate = f.samplerate
        if f.subtype == "PCM_16":
            # A 16-bit file (every engine's here) is looked at as its integers: the same samples
            # found, in half the time of converting them all to floats first.
            samples = f.read(dtype="int16", always_2d=True)
            least = voiced_int16(threshold_db)
            voiced = np.flatnonzero(((samples >= least) | (samples <= -least)).any(axis=1))
            frames = len(samples)
        else:
            data = f.read(dtype="float32", always_2d=True)
            level = np.abs(data).max(axis=1) if len(data) else np.zeros(0, dtype=np.float32)
            voiced = np.flatnonzero(level >= 10 ** (threshold_db / 20))
            frames = len(data)
    if voiced.size == 0:
        first = last = 0
        start = end = 0.0
    else:
        first, last = int(voiced[0]), int(voiced[-1])
        start, end = first / rate, (last + 1) / rate
    return Measurement(frames / rate, start, end, int(rate), frames, first, last)
