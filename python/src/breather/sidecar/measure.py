"""How long a rendered utterance is, and where its speech really starts and ends.

TTS pads silence at both ends of a file. For sync, SuperCollider needs the first and last
voiced samples: it starts the file so that its first voiced sample lands on the start of
the expiration, and ends the expiration ramp on the last one. A sample counts as speech
when its magnitude reaches ``THRESHOLD_DB`` below full scale (-40 dBFS, 0.01): espeak-ng's
padding is digital silence, and its quietest voiced onsets are well above that.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

THRESHOLD_DB = -40.0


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


def measure(path: str | Path, threshold_db: float = THRESHOLD_DB) -> Measurement:
    """Measure a sound file; a file with no voiced sample has start = end = 0."""
    # Imported here, not at the top: a render's sidecar holds no numpy while sclang compiles
    # its class library (cli's _warm_up loads them ahead of the first group).
    import numpy as np
    import soundfile

    data, rate = soundfile.read(str(path), dtype="float32", always_2d=True)
    frames = data.shape[0]
    level = np.abs(data).max(axis=1) if frames else np.zeros(0, dtype=np.float32)
    voiced = np.flatnonzero(level >= 10 ** (threshold_db / 20))
    if voiced.size == 0:
        first = last = 0
        start = end = 0.0
    else:
        first, last = int(voiced[0]), int(voiced[-1])
        start, end = first / rate, (last + 1) / rate
    return Measurement(frames / rate, start, end, int(rate), frames, first, last)
