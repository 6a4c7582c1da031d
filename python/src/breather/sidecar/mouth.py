"""A rendered utterance's mouth track: its phones as visemes and a jaw, sampled at MOUTH_RATE.

``track(phones, duration)`` is a pure function: the phones an engine gave (start, end, IPA, in
seconds from the start of the speech WAV) and the WAV's duration give a float32 array of
``ceil(duration * MOUTH_RATE)`` rows and the channels of ``protocol.MOUTH_CHANNELS``: ``viseme``,
``visemeNext``, ``visemeBlend``, ``jaw``. ``write`` saves it as a float WAV beside the speech.

How the phones become a mouth:

1. **Shapes.** Each phone is its visemes (``visemes.visemes_of``; a diphthong's phone is split
   evenly among its vowels); time without phones is ``sil``; neighbours of one shape are one.
2. **No flicker.** A shape shorter than ``MIN_SHAPE`` would show on one video frame or none: it
   is given to its longer neighbour, except a lip contact (PP, FF: a mouth that never closes on
   "b" looks wrong), which is widened to MIN_SHAPE from its neighbours instead.
3. **Lips lead.** Lips and jaw move ahead of the sound they shape (avatar-protocols.md,
   "Coarticulation"): every shape starts ``LIP_LEAD`` before its phone.
4. **Blends.** Into each shape, ``visemeBlend`` rises from 0 to 1 over ``BLEND`` (smoothstep)
   before the shape's start, ``visemeNext`` naming it; at its start ``viseme`` becomes it and the
   blend is 0 again, so ``(1 - blend) * table[viseme] + blend * table[visemeNext]`` is continuous
   for any table. A ramp takes at most ``RAMP_SHARE`` of the shape before it, so that each shape
   is held whole for a while. While no blend runs, ``visemeNext`` names the coming shape.
5. **Jaw.** Each shape's opening (``visemes.JAW``) is a target at its middle, interpolated
   linearly between; a silence longer than two BLENDs holds 0 from BLEND after its start to BLEND
   before its end: the jaw closes in pauses and before and after the speech.

Without phones there is no track (``speech`` then gives no mouth file).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import soundfile

from breather.protocol import MOUTH_CHANNELS, MOUTH_RATE
from breather.sidecar.tts import Phone
from breather.sidecar.visemes import FF, JAW, PP, SIL, visemes_of

# Lips lead their sound by tens of milliseconds; 30 ms is within what viewers accept of picture
# ahead of sound (BT.1359: +45 ms detectable), so the lead never reads as out of sync.
LIP_LEAD = 0.03
# The time one shape takes to become the next: about four frames at 60 Hz, a quick lip movement.
BLEND = 0.06
# A ramp takes at most this share of the shape before it: each shape is held whole for at least the rest.
RAMP_SHARE = 0.5
# Shorter than this, a shape shows on at most two frames at 60 Hz: flicker, not speech.
MIN_SHAPE = 0.04
CONTACTS = frozenset((PP, FF))  # shapes too telling to drop when short

CHANNELS = len(MOUTH_CHANNELS)
VISEME, NEXT, WEIGHT, JAW_CHANNEL = range(CHANNELS)

Segment = list  # [start s, end s, viseme]


def samples_for(duration: float) -> int:
    """The track's length for a speech WAV of ``duration`` s: rounded up to a whole sample."""
    return max(0, math.ceil(round(duration * MOUTH_RATE, 6)))


def shapes(phones: Sequence[Phone], duration: float) -> list[tuple[float, float, int]]:
    """Steps 1 to 3: the shapes (start, end, viseme) in lip time, tiling 0..duration."""
    segments: list[Segment] = []
    cursor = 0.0
    for start, end, phoneme in phones:
        start, end = max(start, cursor), min(end, duration)
        if end <= start:
            continue
        if start > cursor:
            segments.append([cursor, start, SIL])
        found = visemes_of(phoneme)
        step = (end - start) / len(found)
        for i, viseme in enumerate(found):
            segments.append([start + i * step, end if i == len(found) - 1 else start + (i + 1) * step, viseme])
        cursor = end
    if cursor < duration:
        segments.append([cursor, duration, SIL])
    segments = _without_flicker(_joined(segments))
    # Lips lead: every boundary inside the track moves LIP_LEAD earlier (a first shape clipped to 0).
    led: list[tuple[float, float, int]] = []
    for i, (start, end, viseme) in enumerate(segments):
        start = 0.0 if i == 0 else max(0.0, start - LIP_LEAD)
        end = duration if i == len(segments) - 1 else max(0.0, end - LIP_LEAD)
        if end > start:
            led.append((start, end, viseme))
    return led


def _joined(segments: list[Segment]) -> list[Segment]:
    joined: list[Segment] = []
    for segment in segments:
        if joined and joined[-1][2] == segment[2]:
            joined[-1][1] = segment[1]
        else:
            joined.append(list(segment))
    return joined


def _without_flicker(segments: list[Segment]) -> list[Segment]:
    """Step 2: no shape shorter than MIN_SHAPE, but for a contact that cannot be widened."""
    stuck: set[int] = set()  # ids of contacts already widened as far as they go
    while True:
        short = [s for s in segments if s[1] - s[0] < MIN_SHAPE - 1e-9 and id(s) not in stuck]
        if not short or len(segments) < 2:
            return segments
        segment = min(short, key=lambda s: s[1] - s[0])
        i = next(k for k, s in enumerate(segments) if s is segment)
        before = segments[i - 1] if i > 0 else None
        after = segments[i + 1] if i + 1 < len(segments) else None
        if segment[2] in CONTACTS and segment[2] != SIL:
            missing = MIN_SHAPE - (segment[1] - segment[0])
            for neighbour, side in ((before, 0), (after, 1)):
                if neighbour is None:
                    continue
                spare = max(0.0, (neighbour[1] - neighbour[0]) - MIN_SHAPE)
                take = min(missing / 2 if (before and after) else missing, spare)
                if side == 0:
                    neighbour[1] -= take
                    segment[0] -= take
                else:
                    neighbour[0] += take
                    segment[1] += take
            stuck.add(id(segment))
            continue
        longer = max((n for n in (before, after) if n is not None), key=lambda n: n[1] - n[0])
        longer[0], longer[1] = min(longer[0], segment[0]), max(longer[1], segment[1])
        del segments[i]
        segments = _joined(segments)


def track(phones: Sequence[Phone], duration: float) -> np.ndarray:
    """The mouth track of an utterance (see the module's words): float32, samples x CHANNELS."""
    n = samples_for(duration)
    out = np.zeros((n, CHANNELS), dtype=np.float32)
    if n == 0:
        return out
    t = np.arange(n, dtype=np.float64) / MOUTH_RATE
    found = shapes(phones, n / MOUTH_RATE)
    if not found:
        return out
    starts = np.array([s for s, _, _ in found])
    index = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(found) - 1)
    current = np.array([v for _, _, v in found], dtype=np.float32)
    following = np.array([v for _, _, v in found[1:]] + [found[-1][2]], dtype=np.float32)
    out[:, VISEME] = current[index]
    out[:, NEXT] = following[index]
    # Ramps into each next shape, within the shape before it.
    weight = np.zeros(n)
    for k in range(1, len(found)):
        before_start, shape_start = found[k - 1][0], found[k][0]
        ramp = min(BLEND, RAMP_SHARE * (shape_start - before_start))
        if ramp <= 0:
            continue
        a, b = np.searchsorted(t, shape_start - ramp), np.searchsorted(t, shape_start)
        x = (t[a:b] - (shape_start - ramp)) / ramp
        weight[a:b] = x * x * (3 - 2 * x)
    out[:, WEIGHT] = weight
    out[:, JAW_CHANNEL] = np.interp(t, *_jaw_knots(found))
    return out


def _jaw_knots(found: list[tuple[float, float, int]]) -> tuple[np.ndarray, np.ndarray]:
    times: list[float] = []
    values: list[float] = []
    for start, end, viseme in found:
        if viseme == SIL and end - start > 2 * BLEND:
            times += [start + BLEND, end - BLEND]
            values += [0.0, 0.0]
        else:
            times.append((start + end) / 2)
            values.append(JAW[viseme])
    if found[0][2] == SIL:  # before the speech, shut
        times.insert(0, 0.0)
        values.insert(0, 0.0)
    if found[-1][2] == SIL:
        times.append(found[-1][1])
        values.append(0.0)
    return np.array(times), np.array(values)


def write(path: str | Path, data: np.ndarray) -> None:
    """The track as a float WAV of CHANNELS channels at MOUTH_RATE."""
    soundfile.write(str(path), data, MOUTH_RATE, subtype="FLOAT", format="WAV")
