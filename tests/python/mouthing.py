"""How well a mouth track fits its speech: the figures test_mouth.py asserts and bench_visemes.py prints.

- ``closed``: the share of /p b m/ phones (viseme PP) at whose middle the mouth is closed: the
  track's viseme is PP, or its jaw is under CLOSED_JAW.
- ``vowels``: the share of vowel parts (a diphthong's phone is split as the track splits it) at
  whose middle the track's viseme is that vowel's.
- ``*_dominant``: the same, with the shape that weighs most (visemeNext once visemeBlend >= 0.5).
- ``jaw_r``: the correlation of the jaw with the speech's envelope (RMS in 10 ms windows), and
  ``jaw_lag``, the lag (s, jaw ahead) within LAGS at which it is highest, with that ``jaw_r_best``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import soundfile

from breather.protocol import MOUTH_RATE
from breather.sidecar import mouth
from breather.sidecar.visemes import PP, VOWELS, visemes_of

CLOSED_JAW = 0.15
WINDOW = 0.01  # s, the envelope's windows
LAGS = np.arange(0, 11) * WINDOW  # jaw ahead of the sound by 0..100 ms


def _at(track: np.ndarray, t: float) -> tuple[int, int, float, float]:
    i = min(len(track) - 1, max(0, int(round(t * MOUTH_RATE))))
    row = track[i]
    return int(row[mouth.VISEME]), int(row[mouth.NEXT]), float(row[mouth.WEIGHT]), float(row[mouth.JAW_CHANNEL])


def _dominant(viseme: int, following: int, weight: float) -> int:
    return following if weight >= 0.5 else viseme


def figures(phones: Sequence[tuple[float, float, str]], track: np.ndarray, wav: str) -> dict[str, Any]:
    closed = closed_dominant = lips = 0
    vowel_hits = vowel_dominant = vowels = 0
    for start, end, phoneme in phones:
        shapes = visemes_of(phoneme)
        if shapes == (PP,):
            lips += 1
            viseme, following, weight, jaw = _at(track, (start + end) / 2)
            closed += viseme == PP or jaw < CLOSED_JAW
            closed_dominant += _dominant(viseme, following, weight) == PP or jaw < CLOSED_JAW
        elif all(s in VOWELS for s in shapes):
            step = (end - start) / len(shapes)
            for k, expected in enumerate(shapes):
                vowels += 1
                viseme, following, weight, _ = _at(track, start + (k + 0.5) * step)
                vowel_hits += viseme == expected
                vowel_dominant += _dominant(viseme, following, weight) == expected
    data, rate = soundfile.read(wav, dtype="float64")
    hop = int(round(WINDOW * rate))
    windows = len(data) // hop
    envelope = np.sqrt(np.mean(data[:windows * hop].reshape(windows, hop) ** 2, axis=1))
    per = int(round(WINDOW * MOUTH_RATE))
    opening = track[:, mouth.JAW_CHANNEL].astype(np.float64)
    opening = np.pad(opening, (0, max(0, windows * per - len(opening))))[:windows * per]
    opening = opening.reshape(windows, per).mean(axis=1)
    by_lag = {}
    for lag in LAGS:
        shift = int(round(lag / WINDOW))
        a, b = opening[:windows - shift], envelope[shift:]
        by_lag[float(lag)] = float(np.corrcoef(a, b)[0, 1]) if a.std() > 0 and b.std() > 0 else 0.0
    best = max(by_lag, key=lambda lag: by_lag[lag])
    return {"lip_phones": lips, "closed": closed / lips if lips else 1.0,
            "closed_dominant": closed_dominant / lips if lips else 1.0,
            "vowel_parts": vowels, "vowels": vowel_hits / vowels if vowels else 1.0,
            "vowels_dominant": vowel_dominant / vowels if vowels else 1.0,
            "jaw_r": by_lag[0.0], "jaw_lag": best, "jaw_r_best": by_lag[best]}


def pooled(results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Figures over several utterances: shares weighted by their counts, r's averaged."""
    lips = sum(r["lip_phones"] for r in results)
    vowels = sum(r["vowel_parts"] for r in results)
    out: dict[str, Any] = {"utterances": len(results), "lip_phones": lips, "vowel_parts": vowels}
    for key, weight in (("closed", "lip_phones"), ("closed_dominant", "lip_phones"), ("vowels", "vowel_parts"),
                        ("vowels_dominant", "vowel_parts")):
        total = sum(r[weight] for r in results)
        out[key] = sum(r[key] * r[weight] for r in results) / total if total else 1.0
    for key in ("jaw_r", "jaw_r_best", "jaw_lag"):
        out[key] = float(np.mean([r[key] for r in results]))
    return out
